//! Where a take's motion comes from: the face node, the animation of its morph weights, and the
//! animations that move the node and its ancestors (the head motion).
//!
//! # Which animations
//!
//! Exporters split one take over several animations: Blender 3.4 writes one glTF animation per
//! object's action, so a face's shape-key weights land in one (`KeyAction`) and the keyed head
//! empty's rotation and translation in another (`EmptyAction`). A take is read from:
//!
//! - **the weights animation**: the one animation with a `weights` channel on the face node.
//!   Several such animations (a file of several clips) are an error unless a name picks one
//!   (`--animation NAME`, or `animation = "NAME"` in `dataset.toml`);
//! - **the node motion**: for each translation, rotation and scale of the face node and its
//!   ancestors, the channel of the weights animation itself, or else the one channel of another
//!   animation whose keys lie within the weights' time range (their first and last key, widened
//!   by half a key step). Two animations that both animate one of them over that range are an
//!   error naming both; an animated property with no animation that matches the range (a head
//!   clip of another length) is an error that says so, since dropping it would drop the head
//!   motion without a word.
//!
//! With names given, the weights come from the named animation that has them, the node motion
//! from a named animation where one moves that node (it must then match the weights' time range),
//! else from the others as above. [`Clip::used`] lists the animations used,
//! for `facegen train` to say.

use gltf::animation::Property;
use nalgebra::Matrix4;

use super::animation::{Local, Track, read_track};

/// What a take is sampled from: the weights track and the animated chain of local transforms.
#[derive(Debug)]
pub(super) struct Clip {
    pub weights: Track,
    /// Local transforms from the scene root down to the face node.
    pub chain: Vec<Local>,
    /// The animations used, the weights animation first.
    pub used: Vec<String>,
}

impl Clip {
    pub fn world_from_mesh(&self, t: f64) -> Matrix4<f64> {
        self.chain
            .iter()
            .fold(Matrix4::identity(), |m, local| m * local.at(t))
    }
}

/// An animation's name as messages quote it: `'KeyAction'`, or `animation 2` without a name.
pub(super) fn animation_name(a: &gltf::Animation) -> String {
    a.name()
        .map_or_else(|| format!("animation {}", a.index()), |n| format!("'{n}'"))
}

/// The animations to read `node`'s take from (module docs): `names` empty, any.
pub(super) fn read_clip(
    doc: &gltf::Document,
    node: &gltf::Node,
    targets: usize,
    names: &[String],
    buffers: &[&[u8]],
) -> Result<Clip, String> {
    let allowed = allowed_animations(doc, names)?;
    let (weights_animation, channel) = weights_animation(&allowed, node, names)?;
    let weights = read_track(&channel, targets, buffers)?;
    let span = Span::of(&weights, animation_name(&weights_animation));
    let mut used = vec![weights_animation.index()];
    let mut chain = Vec::new();
    for n in ancestors(doc, node.index())? {
        let Some(n) = doc.nodes().nth(n) else {
            continue;
        };
        let mut tracks: [Option<Track>; 3] = [None, None, None];
        let properties = [Property::Translation, Property::Rotation, Property::Scale];
        for ((slot, property), dim) in tracks.iter_mut().zip(properties).zip([3, 4, 3]) {
            let source = Source {
                node: &n,
                property,
                dim,
            };
            let all: Vec<gltf::Animation> = doc.animations().collect();
            if let Some((animation, track)) =
                source.track(&all, weights_animation.index(), &span, names, buffers)?
            {
                if !used.contains(&animation) {
                    used.push(animation);
                }
                *slot = Some(track);
            }
        }
        chain.push(local(&n, tracks)?);
    }
    let used = used
        .into_iter()
        .filter_map(|i| doc.animations().nth(i).map(|a| animation_name(&a)))
        .collect();
    Ok(Clip {
        weights,
        chain,
        used,
    })
}

/// The animations named (each name must exist), or every animation when none is.
fn allowed_animations<'a>(
    doc: &'a gltf::Document,
    names: &[String],
) -> Result<Vec<gltf::Animation<'a>>, String> {
    if names.is_empty() {
        return Ok(doc.animations().collect());
    }
    let mut allowed = Vec::new();
    for name in names {
        let found: Vec<gltf::Animation> = doc
            .animations()
            .filter(|a| a.name() == Some(name.as_str()))
            .collect();
        if found.is_empty() {
            let all: Vec<String> = doc.animations().map(|a| animation_name(&a)).collect();
            return Err(format!(
                "no animation named '{name}' (the file's animations: {})",
                if all.is_empty() {
                    "none".to_owned()
                } else {
                    all.join(", ")
                }
            ));
        }
        allowed.extend(found);
    }
    Ok(allowed)
}

/// The one animation among `allowed` with a `weights` channel on `node`, and that channel.
fn weights_animation<'a>(
    allowed: &[gltf::Animation<'a>],
    node: &gltf::Node,
    names: &[String],
) -> Result<(gltf::Animation<'a>, gltf::animation::Channel<'a>), String> {
    let mut found: Vec<(gltf::Animation<'a>, gltf::animation::Channel<'a>)> = allowed
        .iter()
        .filter_map(|a| {
            a.channels()
                .find(|c| {
                    c.target().node().index() == node.index()
                        && c.target().property() == Property::MorphTargetWeights
                })
                .map(|c| (a.clone(), c))
        })
        .collect();
    match found.len() {
        1 => found
            .pop()
            .ok_or_else(|| "internal: no animation".to_owned()),
        0 if names.is_empty() => Err(format!(
            "{} has morph targets but no animation of their weights",
            describe(node)
        )),
        0 => Err(format!(
            "none of the animations named ({}) animates the weights of {}",
            names.join(", "),
            describe(node)
        )),
        n => Err(format!(
            "{n} animations animate the weights of {} ({}): pick one clip with --animation \
             NAME (or `animation` in dataset.toml)",
            describe(node),
            found
                .iter()
                .map(|(a, _)| animation_name(a))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// The weights' time range, and how far outside it a node track's keys may lie: half a key step.
struct Span {
    first: f32,
    last: f32,
    slack: f32,
    /// The weights animation, quoted.
    name: String,
}

impl Span {
    fn of(weights: &Track, name: String) -> Self {
        let n = weights.times.len();
        let (first, last) = (weights.times[0], weights.times[n - 1]);
        let step = if n > 1 {
            (last - first) / (n - 1) as f32
        } else {
            0.0
        };
        Self {
            first,
            last,
            slack: (0.5 * step).max(1e-4),
            name,
        }
    }

    fn holds(&self, track: &Track) -> bool {
        let (a, b) = range(track);
        a >= self.first - self.slack && b <= self.last + self.slack
    }
}

fn range(track: &Track) -> (f32, f32) {
    (track.times[0], track.times[track.times.len() - 1])
}

/// One animatable property of a chain node.
struct Source<'a, 'd> {
    node: &'a gltf::Node<'d>,
    property: Property,
    dim: usize,
}

impl Source<'_, '_> {
    /// The track that animates this property over `span` (module docs), with its animation's
    /// index; `None` when nothing animates it. `names`: the animations named, which are looked
    /// at first; every named one that animates the property must match the span.
    fn track(
        &self,
        animations: &[gltf::Animation],
        weights_animation: usize,
        span: &Span,
        names: &[String],
        buffers: &[&[u8]],
    ) -> Result<Option<(usize, Track)>, String> {
        let what = format!("{} {}", describe(self.node), property_name(self.property));
        let mut own = None;
        // Matched and unmatched channels of the named animations [0] and of the others [1].
        let mut matched: [Vec<(usize, String, Track)>; 2] = [Vec::new(), Vec::new()];
        let mut unmatched: [Vec<String>; 2] = [Vec::new(), Vec::new()];
        for a in animations {
            let Some(c) = a.channels().find(|c| {
                c.target().node().index() == self.node.index()
                    && c.target().property() == self.property
            }) else {
                continue;
            };
            let track = read_track(&c, self.dim, buffers)?;
            let group = usize::from(!a.name().is_some_and(|n| names.iter().any(|m| m == n)));
            if a.index() == weights_animation {
                own = Some(track);
            } else if span.holds(&track) {
                matched[group].push((a.index(), animation_name(a), track));
            } else {
                let (a0, b0) = range(&track);
                unmatched[group].push(format!("{} runs {a0:.3}-{b0:.3} s", animation_name(a)));
            }
        }
        let cannot_match = |unmatched: &[String]| {
            format!(
                "{what} cannot be matched to the weights' time range: {}, but the weights ({}) \
                 run {:.3}-{:.3} s; facegen takes head motion only over the weights' time range",
                unmatched.join(", "),
                span.name,
                span.first,
                span.last
            )
        };
        let several = |own: bool, m: &[(usize, String, Track)]| {
            format!(
                "{what} is animated by {}{} over the weights' time range ({:.3}-{:.3} s): name \
                 the animations to use with --animation",
                if own {
                    format!("the weights animation {} and ", span.name)
                } else {
                    String::new()
                },
                m.iter()
                    .map(|(_, n, _)| n.as_str())
                    .collect::<Vec<_>>()
                    .join(" and "),
                span.first,
                span.last
            )
        };
        let [mut named, mut others] = matched;
        if !unmatched[0].is_empty() {
            return Err(cannot_match(&unmatched[0]));
        }
        if let Some(track) = own {
            if !named.is_empty() || (names.is_empty() && !others.is_empty()) {
                let competing = if named.is_empty() { &others } else { &named };
                return Err(several(true, competing));
            }
            return Ok(Some((weights_animation, track)));
        }
        for group in [&mut named, &mut others] {
            match group.len() {
                0 => {}
                1 => return Ok(group.pop().map(|(i, _, t)| (i, t))),
                _ => return Err(several(false, group)),
            }
        }
        if unmatched[1].is_empty() {
            Ok(None)
        } else {
            Err(cannot_match(&unmatched[1]))
        }
    }
}

fn property_name(property: Property) -> &'static str {
    match property {
        Property::Translation => "translation",
        Property::Rotation => "rotation",
        Property::Scale => "scale",
        Property::MorphTargetWeights => "weights",
    }
}

/// A node's local transform with its animated parts.
fn local(n: &gltf::Node, tracks: [Option<Track>; 3]) -> Result<Local, String> {
    Ok(match n.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            if tracks.iter().any(Option::is_some) {
                return Err(format!(
                    "{} has a matrix and is also animated, which glTF forbids",
                    describe(n)
                ));
            }
            Local::Matrix(Matrix4::from_fn(|r, c| f64::from(matrix[c][r])))
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => Local::Trs {
            translation,
            rotation,
            scale,
            tracks,
        },
    })
}

/// `node 3 'face'`.
pub(super) fn describe(node: &gltf::Node) -> String {
    match node.name() {
        Some(name) => format!("node {} '{name}'", node.index()),
        None => format!("node {}", node.index()),
    }
}

/// The node whose mesh has morph targets; when several have, the one whose weights are animated.
pub(super) fn pick_mesh_node(doc: &gltf::Document) -> Result<gltf::Node<'_>, String> {
    let morphs = |n: &gltf::Node| {
        n.mesh()
            .is_some_and(|m| m.primitives().any(|p| p.morph_targets().len() > 0))
    };
    let candidates: Vec<gltf::Node> = doc.nodes().filter(morphs).collect();
    let animated = |n: &gltf::Node| {
        doc.animations().any(|a| {
            a.channels().any(|c| {
                c.target().node().index() == n.index()
                    && c.target().property() == Property::MorphTargetWeights
            })
        })
    };
    match candidates.len() {
        0 => {
            let meshes = doc.nodes().filter(|n| n.mesh().is_some()).count();
            Err(format!(
                "no mesh with morph targets ({meshes} mesh node(s) without): a glTF sequence is a mesh whose morph-target weights are animated"
            ))
        }
        1 => Ok(candidates
            .into_iter()
            .next()
            .ok_or("internal: no candidate")?),
        _ => {
            let live: Vec<gltf::Node> =
                candidates.iter().filter(|n| animated(n)).cloned().collect();
            if live.len() == 1 {
                return Ok(live.into_iter().next().ok_or("internal: no candidate")?);
            }
            let names: Vec<String> = (if live.is_empty() { &candidates } else { &live })
                .iter()
                .map(describe)
                .collect();
            Err(format!(
                "{} meshes with morph targets ({}); facegen reads one face mesh per file",
                names.len(),
                names.join(", ")
            ))
        }
    }
}

/// Node indices from the root down to `node`.
fn ancestors(doc: &gltf::Document, node: usize) -> Result<Vec<usize>, String> {
    let count = doc.nodes().len();
    let mut parent = vec![None; count];
    for n in doc.nodes() {
        for c in n.children() {
            if let Some(other) = parent[c.index()].replace(n.index()) {
                return Err(format!(
                    "node {} has two parents ({other} and {}), which glTF forbids",
                    c.index(),
                    n.index()
                ));
            }
        }
    }
    let mut chain = vec![node];
    while let Some(p) = parent[chain[chain.len() - 1]] {
        if chain.len() > count {
            return Err("the node hierarchy has a cycle".into());
        }
        chain.push(p);
    }
    chain.reverse();
    Ok(chain)
}
