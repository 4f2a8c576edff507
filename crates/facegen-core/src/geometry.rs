//! Geometry (Eq. 12-13): the persons' neutral faces as an asymmetric bilinear model.
//!
//! With one content class (the neutral face) the asymmetric bilinear model
//! `y^s = W^s` reduces to a linear map of a geometry style vector: stacking the neutral faces
//! `n_p` (3 x vertices each, canonical frame, data units) as a persons x 1 x 3V tensor,
//! its HOSVD gives geometry style vectors `g_p` (rows of S) and `n(g) = A ×₁ g ×₃ F`.
//! A convex mix `g = Σ_p α_p g_p` (Eq. 18 when the weights move over time) gives
//! `n(g) = Σ_p α_p n_p` at full rank.

use crate::Result;
use crate::decompose::{Rank, Tucker, hosvd};

/// Decomposes the persons' neutral geometries (each `3 x vertices`), at full rank unless
/// `rank` (the style rank) says otherwise: one neutral face per person is a small basis (95
/// persons of 11,248 vertices: 13 MB), and at full rank a convex mix is exactly the mix of
/// the persons' neutral faces.
pub fn geometry_model(neutrals: &[Vec<f32>], rank: Option<usize>) -> Result<Tucker> {
    let cells: Vec<&[f32]> = neutrals.iter().map(Vec::as_slice).collect();
    let style = rank.map_or(Rank::Full, Rank::Fixed);
    hosvd(&cells, neutrals.len(), 1, [style, Rank::Full, Rank::Full])
}

/// The neutral face for geometry style vector `g`.
pub fn neutral_into(model: &Tucker, g: &[f64], out: &mut [f32]) {
    model.cell_into(g, model.expression_of(0), out);
}
