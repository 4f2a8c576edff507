//! The GPU side: device creation ([`context`]), `#[repr(C)]` buffer types ([`buffers`]),
//! pipelines built once ([`pipelines`]), the face renderer ([`renderer`]) and the offscreen
//! image it draws into ([`target`]). The window (egui paint callback) and the headless modes
//! call the same [`renderer::FaceRenderer::encode_frame`]. (The measured alternative for mix
//! changes, a GPU contraction of the motion basis, lives with the benchmark in
//! `benches/contract/`.)

pub mod buffers;
pub mod context;
pub mod mesh;
pub mod pipelines;
pub mod renderer;
pub mod target;

/// The WGSL sources, by file name (`src/shaders/`).
pub mod shaders {
    /// Every shader of the viewer: (file name, source).
    pub const ALL: [(&str, &str); 4] = [
        ("deform.wgsl", include_str!("../shaders/deform.wgsl")),
        ("normals.wgsl", include_str!("../shaders/normals.wgsl")),
        ("shade.wgsl", include_str!("../shaders/shade.wgsl")),
        ("blit.wgsl", include_str!("../shaders/blit.wgsl")),
    ];

    /// The source of shader `name`.
    ///
    /// # Panics
    /// If `name` is not in [`ALL`] (a programming error: names are constants in this crate).
    #[must_use]
    pub fn source(name: &str) -> &'static str {
        ALL.iter()
            .find(|(n, _)| *n == name)
            .map_or_else(|| panic!("no shader {name}"), |(_, s)| *s)
    }
}
