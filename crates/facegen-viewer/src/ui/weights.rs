//! Weight controls that stay usable with many names (95 persons, 28 expression types):
//! [`weights_ui`] shows a slider per name for short lists, and for long ones a search box, the
//! non-zero weights and the names that match; [`map_ui`] places the style (or expression)
//! vectors on a plane, where a click or a drag sets the weights.

use egui::{Color32, Pos2, Rect, RichText, Sense, Slider, Stroke, TextEdit, Ui, Vec2};

/// Lists longer than this are searchable and show only their non-zero weights and matches.
pub const LONG_LIST: usize = 12;

/// At most this many matches of a search are listed at once.
const MATCHES_SHOWN: usize = 20;

/// Sliders for one weight vector, each followed by its normalized value. Returns whether a
/// weight changed.
pub fn weights_ui(ui: &mut Ui, prefix: &str, names: &[String], weights: &mut [f32]) -> bool {
    if names.len() <= LONG_LIST {
        return sliders_ui(ui, prefix, names, weights, 0..names.len());
    }
    let id = ui.make_persistent_id(("weight search", prefix));
    let mut search: String = ui.data(|d| d.get_temp(id)).unwrap_or_default();
    ui.add(
        TextEdit::singleline(&mut search)
            .hint_text(format!("find one of {} ({prefix})", names.len()))
            .desired_width(f32::INFINITY),
    );
    let needle = search.trim().to_lowercase();
    ui.data_mut(|d| d.insert_temp(id, search));
    let nonzero: Vec<usize> = (0..names.len()).filter(|&i| weights[i] > 0.0).collect();
    let matches: Vec<usize> = if needle.is_empty() {
        Vec::new()
    } else {
        (0..names.len())
            .filter(|&i| weights[i] <= 0.0 && names[i].to_lowercase().contains(&needle))
            .collect()
    };
    let mut changed = sliders_ui(ui, prefix, names, weights, nonzero.iter().copied());
    ui.label(
        RichText::new(format!(
            "{} of {} non-zero; {}",
            nonzero.len(),
            names.len(),
            if needle.is_empty() {
                "type to find others".to_owned()
            } else {
                format!("{} more match", matches.len())
            }
        ))
        .weak(),
    );
    changed |= sliders_ui(
        ui,
        prefix,
        names,
        weights,
        matches.iter().copied().take(MATCHES_SHOWN),
    );
    if matches.len() > MATCHES_SHOWN {
        ui.label(
            RichText::new(format!(
                "and {} more: narrow the search",
                matches.len() - MATCHES_SHOWN
            ))
            .weak(),
        );
    }
    changed
}

/// Sliders for the weights at `shown`.
fn sliders_ui(
    ui: &mut Ui,
    prefix: &str,
    names: &[String],
    weights: &mut [f32],
    shown: impl Iterator<Item = usize>,
) -> bool {
    let total: f32 = weights.iter().sum();
    let mut changed = false;
    for i in shown {
        ui.horizontal(|ui| {
            changed |= ui
                .add(Slider::new(&mut weights[i], 0.0..=1.0).text(format!("{prefix} {}", names[i])))
                .changed();
            let normalized = if total > 0.0 { weights[i] / total } else { 0.0 };
            ui.label(RichText::new(format!("{normalized:.2}")).weak())
                .on_hover_text("normalized weight");
        });
    }
    changed
}

/// The vectors `points` (one per name, e.g. [`crate::state::ViewerState::style_map`]) on a
/// square: a dot per name (its name on hover), a ring at the weighted mean of the current
/// weights. A click or a drag sets the weights from the three names nearest the pointer, by
/// inverse squared distance. Returns whether the weights changed.
pub fn map_ui(ui: &mut Ui, names: &[String], points: &[[f32; 2]], weights: &mut [f32]) -> bool {
    let side = ui.available_width().clamp(120.0, 320.0);
    let (rect, response) = ui.allocate_exact_size(Vec2::splat(side), Sense::click_and_drag());
    let to_screen = placement(points, rect.shrink(10.0));
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 4.0, ui.visuals().extreme_bg_color);
    let dots: Vec<Pos2> = points.iter().map(|&p| to_screen(p)).collect();
    let pointer = response.hover_pos();
    for (i, &dot) in dots.iter().enumerate() {
        let on = weights[i] > 0.0;
        let color = if on {
            ui.visuals().selection.bg_fill
        } else {
            ui.visuals().weak_text_color()
        };
        painter.circle_filled(dot, if on { 4.0 } else { 2.5 }, color);
        if pointer.is_some_and(|p| p.distance(dot) < 8.0) || (on && names.len() <= LONG_LIST) {
            painter.text(
                dot + Vec2::new(5.0, -5.0),
                egui::Align2::LEFT_BOTTOM,
                &names[i],
                egui::FontId::proportional(11.0),
                ui.visuals().text_color(),
            );
        }
    }
    let total: f32 = weights.iter().sum();
    if total > 0.0 {
        let mean = dots
            .iter()
            .zip(weights.iter())
            .fold(Vec2::ZERO, |m, (d, w)| m + d.to_vec2() * (*w / total));
        painter.circle_stroke(mean.to_pos2(), 6.0, Stroke::new(2.0, Color32::WHITE));
    }
    let Some(at) = response
        .interact_pointer_pos()
        .filter(|_| response.is_pointer_button_down_on())
    else {
        return false;
    };
    let new = nearest_weights(&dots, at);
    let changed = new != weights;
    weights.copy_from_slice(&new);
    changed
}

/// Maps plane coordinates into `rect`, the points' bounding box fitted with equal scales.
fn placement(points: &[[f32; 2]], rect: Rect) -> impl Fn([f32; 2]) -> Pos2 {
    let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
    for p in points {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
    let scale = rect.width().min(rect.height()) / extent;
    let centre = [f32::midpoint(lo[0], hi[0]), f32::midpoint(lo[1], hi[1])];
    let mid = rect.center();
    move |p| {
        Pos2::new(
            mid.x + (p[0] - centre[0]) * scale,
            mid.y - (p[1] - centre[1]) * scale,
        )
    }
}

/// Weights of the three dots nearest `at`, by inverse squared distance, summing to 1 (a dot
/// under the pointer gets all of it).
fn nearest_weights(dots: &[Pos2], at: Pos2) -> Vec<f32> {
    let mut order: Vec<usize> = (0..dots.len()).collect();
    order.sort_by(|&a, &b| dots[a].distance_sq(at).total_cmp(&dots[b].distance_sq(at)));
    let mut weights = vec![0.0; dots.len()];
    if let Some(&first) = order.first()
        && dots[first].distance(at) < 4.0
    {
        weights[first] = 1.0;
        return weights;
    }
    let near = &order[..order.len().min(3)];
    let inverse: Vec<f32> = near
        .iter()
        .map(|&i| 1.0 / dots[i].distance_sq(at))
        .collect();
    let sum: f32 = inverse.iter().sum();
    for (&i, v) in near.iter().zip(inverse) {
        weights[i] = v / sum;
    }
    weights
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_click_on_a_dot_picks_it_and_between_dots_blends_the_nearest_three() {
        let dots = [
            Pos2::new(0.0, 0.0),
            Pos2::new(100.0, 0.0),
            Pos2::new(0.0, 100.0),
            Pos2::new(300.0, 300.0),
        ];
        assert_eq!(
            nearest_weights(&dots, Pos2::new(101.0, 1.0)),
            vec![0.0, 1.0, 0.0, 0.0]
        );
        let w = nearest_weights(&dots, Pos2::new(30.0, 30.0));
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert!(w[3] <= 0.0, "the far dot is not among the nearest three");
        assert!(w[0] > w[1] && (w[1] - w[2]).abs() < 1e-6, "{w:?}");
    }

    #[test]
    fn a_long_list_shows_its_non_zero_weights_and_what_the_search_finds() {
        use egui::accesskit::Role;
        use egui_kittest::kittest::Queryable as _;

        struct List {
            names: Vec<String>,
            weights: Vec<f32>,
        }
        let names: Vec<String> = (0..40).map(|i| format!("p{i:02}")).collect();
        let mut weights = vec![0.0; 40];
        weights[3] = 1.0;
        let mut h = egui_kittest::Harness::builder()
            .with_size(Vec2::new(400.0, 900.0))
            .build_ui_state(
                |ui, l: &mut List| {
                    weights_ui(ui, "style", &l.names, &mut l.weights);
                },
                List { names, weights },
            );
        h.run();
        let sliders =
            |h: &egui_kittest::Harness<'_, List>| h.query_all_by_role(Role::Slider).count();
        assert_eq!(sliders(&h), 1, "only the non-zero weight has a slider");
        assert!(
            h.query_by_role_and_label(Role::Slider, "style p03")
                .is_some()
        );

        h.get_by_role(Role::TextInput).focus();
        h.run();
        h.get_by_role(Role::TextInput).type_text("p1");
        h.run();
        assert_eq!(sliders(&h), 11, "p03 and the ten names with p1 in them");
        h.get_by_role_and_label(Role::Slider, "style p12")
            .set_value_accesskit(0.5);
        h.run();
        assert!((h.state().weights[12] - 0.5).abs() < 1e-6);
        assert!((h.state().weights[3] - 1.0).abs() < 1e-6);
    }
}
