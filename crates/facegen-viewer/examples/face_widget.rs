//! A face inside your own eframe app: your own sliders pick the style and expression mix, and a
//! [`FaceView`] shows it beside them, playing on its own clock. A second, smaller view shows a
//! transition between the first and last expression at a phase your slider sets.
//!
//! ```text
//! cargo run --release -p facegen-viewer --example face_widget [-- MODEL.facegen]
//! ```
//!
//! Without a model it trains one on the built-in demo data (`assets/demo`). `--frames N` closes
//! the window after N frames, and `--screenshot OUT.png` writes the window's last frame first
//! (scripted runs; `xvfb-run -a` gives it a display on a machine without one).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use facegen_core::{Mix, Model, TrainConfig, train};
use facegen_viewer::{FaceView, Shading};

struct FaceApp {
    model: Arc<Model>,
    style: Vec<f32>,
    expression: Vec<f32>,
    colormap: bool,
    transition_phase: f64,
    // Scripted runs only.
    frames_left: Option<usize>,
    screenshot: Option<PathBuf>,
    asked_for_screenshot: bool,
    saved: Arc<AtomicBool>,
}

impl FaceApp {
    fn controls_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Your controls");
        ui.label("Style");
        for (name, w) in self.model.persons().iter().zip(&mut self.style) {
            ui.add(egui::Slider::new(w, 0.0..=1.0).text(name));
        }
        ui.label("Expression");
        for (name, w) in self.model.expressions().iter().zip(&mut self.expression) {
            ui.add(egui::Slider::new(w, 0.0..=1.0).text(name));
        }
        ui.checkbox(&mut self.colormap, "colour by displacement");
        ui.separator();
        ui.label("Transition, first to last expression");
        ui.add(egui::Slider::new(&mut self.transition_phase, 0.0..=1.0).text("phase"));
    }

    /// After `--frames` frames: writes the screenshot (when asked for), then closes the window.
    fn script(&mut self, ui: &egui::Ui) {
        let Some(left) = self.frames_left.as_mut() else {
            return;
        };
        ui.ctx().request_repaint();
        if *left > 0 {
            *left -= 1;
            return;
        }
        match self.screenshot.take() {
            Some(path) => {
                let saved = Arc::clone(&self.saved);
                ui.ctx().request_screenshot(move |image| {
                    let [w, h] = image.size;
                    let rgba = image
                        .pixels
                        .iter()
                        .flat_map(egui::Color32::to_array)
                        .collect();
                    match image::RgbaImage::from_raw(w as u32, h as u32, rgba)
                        .map(|i| i.save(&path))
                    {
                        Some(Ok(())) => println!("wrote {}", path.display()),
                        Some(Err(e)) => eprintln!("{}: {e}", path.display()),
                        None => eprintln!("the screenshot has the wrong size"),
                    }
                    saved.store(true, Ordering::Release);
                });
            }
            None if self.saved.load(Ordering::Acquire) || !self.asked_for_screenshot => {
                ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            }
            None => {} // the screenshot is on its way
        }
    }
}

impl eframe::App for FaceApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        egui::Panel::left("controls")
            .default_size(280.0)
            .show(ui, |ui| self.controls_ui(ui));
        egui::CentralPanel::default().show(ui, |ui| {
            // Mix::new normalizes the weights; all zero is an error to show, not a face.
            match Mix::new(&self.model, &self.style, &self.expression, &self.style) {
                Ok(mix) => {
                    let shading = Shading {
                        colormap: self.colormap,
                        ..Shading::default()
                    };
                    let height = ui.available_height();
                    ui.label("Your mix, playing on the view's own clock (drag to turn it)");
                    ui.add(
                        FaceView::of_mix(&self.model, &mix, None)
                            .shading(shading)
                            .size(egui::vec2(ui.available_width(), height * 0.65)),
                    );
                    // The same person moving from the first to the last expression in one cycle.
                    let x = self.model.expressions().len();
                    let first = Mix::new(&self.model, &self.style, &one_hot(x, 0), &self.style);
                    let last = Mix::new(&self.model, &self.style, &one_hot(x, x - 1), &self.style);
                    if let (Ok(first), Ok(last)) = (first, last) {
                        ui.label(
                            "The same person from the first to the last expression, at your phase",
                        );
                        ui.add(
                            FaceView::of_mix(&self.model, &first, Some(&last))
                                .phase(self.transition_phase)
                                .id_salt("transition")
                                .size(egui::vec2(ui.available_width(), ui.available_height())),
                        );
                    }
                }
                Err(e) => {
                    ui.colored_label(ui.visuals().error_fg_color, e.to_string());
                }
            }
        });
        self.script(ui);
    }
}

fn one_hot(n: usize, i: usize) -> Vec<f32> {
    (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut model_path = None;
    let (mut frames_left, mut screenshot) = (None, None);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => frames_left = Some(args.next().ok_or("--frames N")?.parse()?),
            "--screenshot" => {
                screenshot = Some(PathBuf::from(args.next().ok_or("--screenshot OUT.png")?));
            }
            _ => model_path = Some(PathBuf::from(a)),
        }
    }
    let model = if let Some(path) = model_path {
        Model::load(&path)?
    } else {
        let demo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo");
        train(
            &facegen_core::read::read_dataset(&demo)?,
            &TrainConfig::default(),
        )?
    };
    let model = Arc::new(model);
    let app = FaceApp {
        style: one_hot(model.persons().len(), 0),
        expression: one_hot(model.expressions().len(), 0),
        model,
        colormap: false,
        transition_phase: 0.5,
        frames_left,
        asked_for_screenshot: screenshot.is_some(),
        screenshot,
        saved: Arc::default(),
    };
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("facegen: a face in your own app")
            .with_inner_size([960.0, 640.0]),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "face_widget",
        options,
        Box::new(|cc| {
            let render_state = cc
                .wgpu_render_state
                .as_ref()
                .ok_or("eframe started without wgpu")?;
            // Once: the views keep their GPU resources with egui-wgpu's renderer.
            FaceView::install(render_state);
            Ok(Box::new(app))
        }),
    )?;
    Ok(())
}
