//! Command-line arguments (clap derive). The `--help` text is the user's manual.

use std::path::PathBuf;

use clap::builder::TypedValueParser;
use clap::{Args, Parser, Subcommand, ValueEnum};
use facegen_core::Units;
use facegen_core::estimate::StyleEstimate;
use facegen_core::export::Format;

use crate::mix::Weights;

#[derive(Debug, Parser)]
#[command(
    name = "facegen",
    version,
    about = "Learn how people perform facial expressions from tracked 3D face sequences, and synthesize new ones",
    long_about = "facegen implements Lee & Samaras, \"Analysis and Synthesis of Facial Expressions Using \
Decomposable Nonlinear Generative Models\": each tracked sequence (one person performing one expression \
type, neutral to neutral) is embedded on the unit circle, mapped by a generalized RBF, and the coefficients \
of all sequences are decomposed by HOSVD into style (person) and expression factors. New sequences are \
synthesized for any mix of styles, expression types and face geometries, with head motion.",
    after_help = "Start with `facegen demo`, which trains on the built-in data and exports a few sequences."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Train a model on a folder of tracked sequences.
    #[command(after_help = "Examples:\n  facegen train data/ -o smiles.facegen\n  \
facegen train captures/ --units m -o captures.facegen\n\n\
Data layouts: <DATA>/<person>/<expression>/*.obj (one obj per frame), or \
<DATA>/<person>/<expression>.npy (frames x vertices x 3) with <DATA>/topology.obj, \
<DATA>/<person>/<expression>.glb (a morph-target animation, e.g. a facegen glb export). \
A <DATA>/dataset.toml may set units (units = \"m\"), frame rates (fps = 60, or per person: \
[person.alice] fps = 30) and name the sequences ([[sequence]] tables; without them the folder is \
walked). With known units the errors are also printed in mm.\n\n\
glTF takes (e.g. from Blender's glTF exporter): the weights come from the animation of the face's \
morph weights, the head motion from every animation that moves the face node or its parents over \
the same time range (Blender writes one animation per object); --animation NAME picks the clip in a \
file of several. Split vertices (flat shading) are welded back unless --no-weld; the output names the \
animations used and the vertex counts.")]
    Train(TrainArgs),
    /// Show what a model contains.
    #[command(after_help = "Example:\n  facegen info smiles.facegen --json")]
    Info(InfoArgs),
    /// Per-sequence reconstruction error of a model against a dataset.
    #[command(
        after_help = "Example:\n  facegen eval smiles.facegen data/ --json\n\n\
Sequences whose person or expression the model does not know are listed as skipped."
    )]
    Eval(EvalArgs),
    /// Synthesize a sequence for a mix of styles, expressions and geometries and write it.
    #[command(
        after_help = "Examples:\n  facegen export smiles.facegen --style alice=1 --expression soft_affection=1 -o out/\n  \
facegen export smiles.facegen --style alice=0.5,bruno=0.5 --expression soft_affection=0.75,devious_smirk=0.25 --format npy -o mix.npy\n  \
facegen export smiles.facegen --style chen=1 --expression soft_affection=1 --to-expression devious_smirk=1 -o transition/\n  \
facegen export smiles.facegen --style alice=1 --expression soft_affection=1 --to-geometry bruno=1 --fps 30 -o morph.glb\n  \
facegen export captures.facegen --style D=0.5,E=0.5 --expression smile=1 --fps 60 --seconds 2 --units m -o mix.glb\n\n\
Weights are normalized to sum 1; names not given get weight 0. glb / gltf exports are one mesh with morph \
targets and an animation of their weights (plus head motion), not baked frames. A mix lasts its training \
takes' lengths in seconds blended by the weights (a mix of a 30 fps and a 60 fps person plays at the right \
speed) and is written at its heaviest cell's rate; a training cell comes out at exactly its own frame \
count and rate. Positions are in the training data's units unless --units converts them."
    )]
    Export(ExportArgs),
    /// Train on the built-in demo data and export a few sequences.
    #[command(after_help = "Example:\n  facegen demo --out demo-out")]
    Demo(DemoArgs),
    /// Regenerate the built-in demo data (deterministic) into a folder, or with --rig bake
    /// capture-like data of any size (FaMoS: 95 persons x 28 types) from the ICT-FaceKit rig.
    #[command(
        name = "demo-data",
        after_help = "Examples:\n  facegen demo-data assets/demo\n  \
facegen demo-data --rig ../shared/data/ict-face --persons 95 --expressions 28 --seconds 2.2 --fps 30 --seed 1 famos/\n  \
facegen demo-data --rig ../shared/data/ict-face --persons 12 --seconds 2.4 --dry-run small/\n\n\
The first writes FaMoS's size: 2660 takes, 24.43 GB of float32 positions; --dry-run prints what a bake \
would write (takes, frames, bytes) and writes nothing. \
Without --rig this writes the built-in data (3 persons x 3 smile types, 8.9 MB). With --rig (an ICT-FaceKit \
folder: neutral.obj, expressions.npy, expressions.txt, identities.npy) each person gets their own neutral face \
(identity modes), pace (0.8-1.25x --seconds), per-shape gains, asymmetry and timing; each expression type is \
a fixed mix of a few blendshapes; each take runs neutral -> apex -> (almost) neutral with drifting head motion \
about a neck pivot, a blink, smooth and white tracking noise and one tracker glitch. Files: topology.obj, \
dataset.toml (units = \"cm\", fps), <person>/<type>.npy float32 (frames, 11248, 3), and truth.json last. The \
folder must be new or empty. Takes are baked in parallel, one in memory per thread, each written to a \
temporary file and renamed; the bytes depend only on --seed (and the sizes), not on --threads. \
`facegen train OUT` reads the result."
    )]
    DemoData(DemoDataArgs),
    /// Open the live viewer: play and edit an expression (or render offscreen with --screenshot / --bench).
    #[command(after_help = "Examples:\n  facegen view smiles.facegen\n  \
facegen view smiles.facegen --style alice=0.5,bruno=0.5 --expression soft_affection=0.75,devious_smirk=0.25\n  \
facegen view smiles.facegen --style alice=1 --expression soft_affection=1 --to-style chen=1 --to-expression devious_smirk=1\n  \
facegen view smiles.facegen --screenshot face.png --phase 0.4 --size 800x600 --colormap\n  \
facegen view smiles.facegen --bench --frames 300 --size 1280x720\n  \
facegen view smiles.facegen --rig ict-face/ --style alice=1 --expression soft_affection=1\n\n\
Without --style / --expression the viewer opens on the first person performing the first expression type. \
The --to- options make a transition within the cycle, as `facegen export` does (the panel shows it under \
\"Transition\" and \"Geometry morph\"). In the window: drag to orbit, right/middle drag (or shift-drag) to pan, scroll to zoom, double-click to \
reset the camera. --screenshot and --bench need no window or X server (a software Vulkan adapter such as \
Mesa's lavapipe works). --phase is normalized time, 0 (neutral) to 1 (neutral again). With --rig the panel's \
\"Rig\" section shows the rig's weights fitted to the mix over one cycle (as `facegen export --rig` fits them), \
and its export box writes them (.csv Live Link Face, .json, or the rig animated as .glb / .gltf).")]
    View(ViewArgs),
    /// Estimate the expression type and style of a new performance (Eq. 17).
    #[command(
        after_help = "Examples:\n  facegen analyze smiles.facegen new/smile_01/\n  \
facegen analyze smiles.facegen data/S/coy_flirtation.npy --json\n  \
facegen analyze smiles+sam.facegen sam_smirk/ --reference sam/devious_smirk/ sam/coy_flirtation.npy\n\n\
The sequence (a folder of obj frames, an npy with a topology.obj beside it or one folder up, or a glb / gltf \
animation) must be \
tracked on the model's mesh. It goes through the training stages (head motion removed, embedding, GRBF \
mapping), then the expression type with the smallest motion-space residual is reported with convex style \
and expression weights."
    )]
    Analyze(AnalyzeArgs),
    /// Learn a new person's style from their sequences and add them to a model as a named style.
    #[command(
        name = "add-person",
        after_help = "Examples:\n  \
facegen add-person smiles.facegen --name sam sam/coy_flirtation.npy -o smiles+sam.facegen\n  \
facegen add-person smiles.facegen --name sam soft_affection=sam/take3/ sam/smirk.npy -o smiles+sam.facegen\n  \
facegen export smiles+sam.facegen --style sam=1 --expression devious_smirk=1 -o sam_smirk/\n\n\
Each SEQUENCE is a path, whose expression type is classified (Eq. 17), or TYPE=PATH. Each type at most \
once. The new person gets a motion style and a head-motion style (convex mixes of the model's), their \
neutral geometry, and timing: their own for the types they performed, the training persons' mean otherwise."
    )]
    AddPerson(AddPersonArgs),
    /// Leave-one-person-out cross-validation of style transfer, against two baselines; with
    /// --cells, leave-one-cell-out of the missing-cell fill.
    #[command(
        after_help = "Examples:\n  facegen crossval data/\n  facegen crossval data/ --hold-out S --json\n  \
facegen crossval data/ --cells\n  facegen crossval data/ --cells --hold-out D/smile,K/smirk\n\n\
For each held-out person a model is trained on the others; each of their sequences is classified and \
its style estimated, then their other expression types are predicted and compared with their real \
sequences at equal phase (facial motion, head motion removed; mean per-vertex distance, data units, \
and also mm where the units are known: dataset.toml or --units). \
Baselines on the same splits: the mean of the training persons, and a linear multilinear model (HOSVD \
of phase-aligned frames, the same style estimation). `floor` is the real sequence against its own fit.\n\n\
With --cells, each observed cell (a person's take of a type) whose removal leaves the grid trainable is \
held out in turn: the model is trained on the rest (the data may miss other cells too), and the cell as \
training fills it (low-rank, additive and expression-mean fills) is compared with the real take the same \
way, beside the mean baseline: the other persons' phase-aligned motion of that type on this person's \
neutral face."
    )]
    Crossval(CrossvalArgs),
    /// Figures of a model for a paper: displacement (Fig. 1), style and expression vectors (Fig. 4), timing.
    #[command(
        after_help = "Examples:\n  facegen plot smiles.facegen --out figures/\n  \
facegen plot smiles.facegen --data data/ --out figures/\n\n\
Writes displacement, style_vectors, expression_vectors and timing, each as .png and .svg. Displacement \
is of the model's reconstruction of each training sequence, or of the real sequences with --data. \
PNG text needs DejaVu Sans (Debian: fonts-dejavu-core; or set FACEGEN_FONT to a .ttf)."
    )]
    Plot(PlotArgs),
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Dataset folder.
    pub data: PathBuf,
    /// Model file to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// What one unit of the data's positions is: m, cm or mm (for data without a dataset.toml
    /// saying so; one that says otherwise is an error). Nothing is rescaled: the model records
    /// the units, prints errors also in mm, and can export in other units.
    #[arg(long, value_parser = units_parser())]
    pub units: Option<Units>,
    #[command(flatten)]
    pub gltf: GltfArgs,
    #[command(flatten)]
    pub train: TrainOptions,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// How glTF takes are read (`train`, `eval`).
#[derive(Debug, Args)]
pub struct GltfArgs {
    /// Read only the glTF animation(s) of this name (repeat for several: the weights' clip and
    /// the one that moves the head); default: the one animation of the face's weights and every
    /// animation of its head over the same time range. A dataset.toml `animation` key wins.
    #[arg(long = "animation", value_name = "NAME")]
    pub animations: Vec<String>,
    /// Keep a glTF file's split vertices instead of merging those whose base position and
    /// morph targets are identical (by default flat-shaded exports are welded back to the mesh).
    #[arg(long)]
    pub no_weld: bool,
}

/// How a model is trained (`train`, and each fold of `crossval`); unset options keep the
/// core's defaults.
#[derive(Debug, Args)]
pub struct TrainOptions {
    /// Number of GRBF centres on the unit circle.
    #[arg(long)]
    pub centers: Option<usize>,
    /// GRBF kernel.
    #[arg(long, value_enum)]
    pub kernel: Option<KernelArg>,
    /// Ridge smoothing of the kernel coefficients (relative).
    #[arg(long)]
    pub smoothing: Option<f64>,
    /// Keep only this many style modes (default: chosen by --energy).
    #[arg(long)]
    pub style_rank: Option<usize>,
    /// Keep only this many expression modes (default: chosen by --energy).
    #[arg(long)]
    pub expression_rank: Option<usize>,
    /// Keep only this many coefficient modes (default: chosen by --energy).
    #[arg(long)]
    pub coefficient_rank: Option<usize>,
    /// Where no rank is given, each mode of the motion decomposition keeps the fewest components
    /// that hold at least this fraction of its energy (of the motion over a cycle; in (0, 1],
    /// default 0.999); 1 is full rank.
    #[arg(long, value_name = "FRACTION")]
    pub energy: Option<f64>,
    /// Keep every mode at its full numerical rank (the same as --energy 1): the model
    /// reproduces each training cell, and its file is as large as the coefficient tensor.
    #[arg(long, conflicts_with = "energy")]
    pub full_rank: bool,
    /// Keep the coefficient components at the tracking noise's floor too: by default, on
    /// 100 or more cells whose singular values end in a flat tail (every take's own noise),
    /// the coefficient rank stops where that floor begins, even short of --energy.
    #[arg(long)]
    pub keep_noise: bool,
    /// The paper's strictly periodic mapping: no drift terms, so every take is modelled as
    /// ending where it began (head pose and face).
    #[arg(long)]
    pub periodic: bool,
    /// How cells without a sequence (a person who did not perform a type) are filled: a
    /// low-rank Tucker fit of the observed cells, iterated (EM); person + expression means; or
    /// the expression's mean over the persons who performed it.
    #[arg(long, value_enum, default_value_t = FillArg::LowRank)]
    pub fill: FillArg,
    /// Style and expression ranks of the low-rank fill, e.g. `2,3` (default: chosen by
    /// leave-one-cell-out on the observed cells).
    #[arg(long, value_delimiter = ',', num_args = 1, value_parser = clap::value_parser!(usize), value_name = "STYLE,EXPRESSION")]
    pub fill_ranks: Option<Vec<usize>>,
    /// Memory training may use, e.g. `8G`, `512M`, `16GiB` (default: what is available when it
    /// starts). Where the motion coefficients (sequences x terms x 3 x vertices floats) take
    /// more than half of it, they are written to a temporary file in --spill-dir and read back
    /// from there in blocks (slower, but training fits).
    #[arg(long, value_name = "SIZE", value_parser = parse_bytes)]
    pub memory: Option<u64>,
    /// Folder for that file; it needs room for the coefficients (default: the model's folder
    /// for `train`, the system's temporary folder for `crossval`). The file has no name there
    /// and is gone when training ends, however it ends.
    #[arg(long, value_name = "DIR")]
    pub spill_dir: Option<PathBuf>,
}

/// `--memory`: bytes, with an optional k, M, G or T (powers of 1000) or Ki, Mi, Gi or Ti
/// (powers of 1024) and an optional `B`; decimals allowed (`1.5G`).
fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let t = t.strip_suffix(['B', 'b']).unwrap_or(t);
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale: f64 = match unit {
        "" => 1.0,
        "k" | "K" => 1e3,
        "M" => 1e6,
        "G" => 1e9,
        "T" => 1e12,
        "Ki" => 1024.0,
        "Mi" => 1024.0_f64.powi(2),
        "Gi" => 1024.0_f64.powi(3),
        "Ti" => 1024.0_f64.powi(4),
        _ => {
            return Err(format!(
                "unknown unit '{unit}' in '{text}': use k, M, G, T, Ki, Mi, Gi or Ti"
            ));
        }
    };
    match number.parse::<f64>() {
        Ok(n) if n.is_finite() && n > 0.0 && n * scale < 1.8e19 => Ok((n * scale).round() as u64),
        _ => Err(format!(
            "'{text}' is not a size in bytes (e.g. 8G, 512M, 16GiB)"
        )),
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum FillArg {
    LowRank,
    Additive,
    ExpressionMean,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum KernelArg {
    Gaussian,
    ThinPlate,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Model file.
    pub model: PathBuf,
    /// Print JSON (keys include persons, expressions, vertices, faces, centers, ranks, and
    /// cells: person, expression, observed (false where training filled the cell), frames).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Model file.
    pub model: PathBuf,
    /// Dataset folder to compare with.
    pub data: PathBuf,
    #[command(flatten)]
    pub gltf: GltfArgs,
    /// Print JSON: a list of sequences with person, expression, mean and max error.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
#[command(
    mut_arg("style", |a| a.required(true)),
    mut_arg("expression", |a| a.required(true))
)]
pub struct ExportArgs {
    /// Model file.
    pub model: PathBuf,
    #[command(flatten)]
    pub mix: MixArgs,
    /// Number of frames, spread over one performance (default: the mix's length in seconds at
    /// the output rate; see --fps).
    #[arg(long, conflicts_with = "seconds")]
    pub frames: Option<usize>,
    /// Length of the performance in seconds, first frame to last (default: the training takes'
    /// lengths blended by the mix): seconds x fps + 1 frames.
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Leave the head still (canonical frame) instead of synthesizing head motion.
    #[arg(long)]
    pub no_head_motion: bool,
    /// Output format: obj (a folder of frames), npy, glb (morph targets + animation), gltf
    /// (the same as JSON); with --rig: csv (Live Link Face), json, glb or gltf (the rig
    /// animated). Default: from the output's extension; anything else is a folder.
    #[arg(long, value_parser = output_format_parser())]
    pub format: Option<String>,
    #[command(flatten)]
    pub rig: RigArgs,
    /// Frames per second of the output (frame t plays at t / fps seconds; glb / gltf keyframes
    /// are at those times). Default: the training rate of the mix's heaviest cell (30 when the
    /// data stated none). Another rate resamples the performance to the same length in seconds,
    /// when the training data stated its rates (dataset.toml fps); otherwise the frames are the
    /// training frame counts blended by the mix, played at this rate.
    #[arg(long)]
    pub fps: Option<f32>,
    /// Write positions in these units: m, cm or mm (default: metres for glb / gltf, glTF's
    /// unit, where the model knows its units; the model's own otherwise). Needs a model
    /// trained with known units.
    #[arg(long, value_parser = units_parser())]
    pub units: Option<Units>,
    /// glb / gltf: leave the morph targets without normal deltas (engines then shade every
    /// frame with the first frame's normals).
    #[arg(long)]
    pub no_normals: bool,
    /// glb / gltf: at most N morph targets (runtimes that morph only a few at once): the
    /// first N principal components of the motion, exact where its rank allows; the error is
    /// printed.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub max_targets: Option<u32>,
    /// Output: a folder for obj frames, a file for npy, glb or gltf (with --rig: csv, json,
    /// glb or gltf).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// A blendshape rig driven by the synthesis (`export --rig`, `view --rig`).
#[derive(Debug, Args)]
pub struct RigArgs {
    /// Drive this blendshape rig (export: its weights instead of the model's own mesh; view:
    /// its weight curves in the panel, and rig exports): a folder with neutral.obj (or .ply)
    /// and one obj / ply per shape, ICT-FaceKit's neutral.obj + expressions.npy +
    /// expressions.txt, or a .glb / .gltf with named morph targets. It must have the model's
    /// vertex count; it is aligned (and scaled by a power of ten where its units differ) to the
    /// model's mean neutral.
    #[arg(id = "rig", long = "rig", value_name = "RIG")]
    pub path: Option<PathBuf>,
    /// With --rig, for csv outputs: a JSON object from rig shape names to ARKit names (or null)
    /// overriding the default name map (ICT-FaceKit's names to ARKit's, see docs/rigs.md).
    #[arg(
        id = "rig_map",
        long = "rig-map",
        value_name = "FILE",
        requires = "rig"
    )]
    pub map: Option<PathBuf>,
    /// With --rig: temporal smoothness of the fitted weights (0: each frame on its own; 1: a
    /// change of 1 between frames costs as much as an average shape's whole motion).
    #[arg(
        id = "rig_smoothing",
        long = "rig-smoothing",
        value_name = "RIG_SMOOTHING",
        default_value_t = 0.0,
        requires = "rig"
    )]
    pub smoothing: f64,
    /// With --rig: sparsity of the fitted weights (an L1 cost per unit weight, in the same
    /// scale as --rig-smoothing).
    #[arg(
        id = "rig_sparsity",
        long = "rig-sparsity",
        value_name = "RIG_SPARSITY",
        default_value_t = 0.0,
        requires = "rig"
    )]
    pub sparsity: f64,
}

/// The mix shown or exported, and the one a transition reaches at the end of the cycle
/// (`export` and `view`). Each is `NAME=W[,NAME=W...]`: weights are normalized to sum 1, names
/// not given get weight 0.
#[derive(Debug, Args)]
pub struct MixArgs {
    /// Style weights per person, NAME=W[,NAME=W...].
    #[arg(long, value_name = "NAME=W,...")]
    pub style: Option<Weights>,
    /// Expression weights per expression type, NAME=W[,NAME=W...].
    #[arg(long, value_name = "NAME=W,...")]
    pub expression: Option<Weights>,
    /// Geometry (neutral face) weights per person (default: the style weights).
    #[arg(long, value_name = "NAME=W,...")]
    pub geometry: Option<Weights>,
    /// Transition: the style weights reached at the end of the cycle (the geometry follows
    /// them unless --to-geometry is given).
    #[arg(long, value_name = "NAME=W,...")]
    pub to_style: Option<Weights>,
    /// Transition: the expression weights reached at the end of the cycle (Fig. 6).
    #[arg(long, value_name = "NAME=W,...")]
    pub to_expression: Option<Weights>,
    /// Geometry morph: the geometry weights reached at the end of the cycle (Eq. 18).
    #[arg(long, value_name = "NAME=W,...")]
    pub to_geometry: Option<Weights>,
}

/// `--units`: m, cm, mm, listed in `--help` and parsed by [`Units`]' `FromStr`.
fn units_parser() -> impl TypedValueParser<Value = Units> {
    clap::builder::PossibleValuesParser::new(Units::ALL.map(Units::symbol))
        .try_map(|name| name.parse::<Units>())
}

/// `--style`: core's style estimates, listed in `--help`.
fn style_parser() -> impl TypedValueParser<Value = StyleEstimate> {
    clap::builder::PossibleValuesParser::new(StyleEstimate::ALL.map(|(_, n)| n))
        .try_map(|name| name.parse::<StyleEstimate>())
}

/// `--format`: core's format names, listed in `--help` and parsed by [`Format`]'s `FromStr`.
fn output_format_parser() -> clap::builder::PossibleValuesParser {
    let rig_only = ["csv", "json"];
    clap::builder::PossibleValuesParser::new(
        Format::ALL.map(Format::name).into_iter().chain(rig_only),
    )
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Folder for the exported sequences and the model.
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// Demo dataset folder (default: the built-in assets/demo).
    #[arg(long)]
    pub data: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct DemoDataArgs {
    /// Folder to write (npy layout: `topology.obj` and `PERSON/EXPRESSION.npy`).
    pub out: PathBuf,
    /// ICT-FaceKit folder to bake capture-like data from (instead of the built-in demo data).
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// Number of persons (with --rig; default 95).
    #[arg(long)]
    pub persons: Option<usize>,
    /// Number of expression types, at most 28 (with --rig; default 28).
    #[arg(long)]
    pub expressions: Option<usize>,
    /// Nominal take length in seconds; each person's pace scales it by 0.8-1.25 (with --rig;
    /// default 2.4).
    #[arg(long)]
    pub seconds: Option<f32>,
    /// Frame rate of every take (with --rig; default 30).
    #[arg(long)]
    pub fps: Option<f32>,
    /// Seed of every random draw (default 1; without --rig, of the noise only).
    #[arg(long)]
    pub seed: Option<u64>,
    /// White tracking noise per coordinate, centimetres (default 0.008 with --rig, 0 without).
    #[arg(long)]
    pub noise: Option<f32>,
    /// Worker threads (with --rig; default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the takes, frames and bytes a --rig bake would write, and write nothing.
    #[arg(long)]
    pub dry_run: bool,
}

#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// Model file.
    pub model: PathBuf,
    /// The sequence: a folder of obj or ply frames, an .npy file, or a .glb / .gltf animation.
    pub sequence: PathBuf,
    /// Also compare the sequence at equal phase with each of these sequences of one person (e.g. a
    /// synthesized performance with their real ones): mean per-vertex distance of the facial
    /// motion, data units. They are observed together, as cross-validation observes a held-out
    /// person: their neutral face is estimated from all of them.
    #[arg(long, num_args = 1..)]
    pub reference: Vec<PathBuf>,
    /// Print JSON with keys "expression" (the type), "expression_weights" and "style_weights"
    /// (name -> weight), "style_vector", "expression_vector", "residuals" (type -> RMS residual),
    /// "residual", "motion_rms" and, with --reference, "reference_errors" (path -> error).
    #[allow(
        clippy::doc_markdown,
        reason = "--help text: JSON keys are shown as they are spelled"
    )]
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct AddPersonArgs {
    /// Model file.
    pub model: PathBuf,
    /// Name of the new person (must not be in the model yet).
    #[arg(long)]
    pub name: String,
    /// The person's sequences: PATH (type classified) or TYPE=PATH.
    #[arg(required = true, num_args = 1..)]
    pub sequences: Vec<String>,
    /// Frames per second of the sequences (default: not stated; they then play at the model's
    /// rate). The types not performed last the training persons' mean in seconds at this rate.
    #[arg(long)]
    pub fps: Option<f32>,
    /// How the new style is estimated. habit: the paper's convex weights of the training
    /// persons (Eq. 15-17), plus the person's left-right asymmetry beyond that mix as a gain on
    /// each other type's motion, plus the takes' residual reduced to one pattern that moves with
    /// the expression (blinks and glitches left out), carried to each other type along its own
    /// time course; offset: least squares in the span of the training styles (ridge toward the mean
    /// style), plus the whole part of the takes that span cannot explain, carried over to the
    /// other types; span: offset's first part alone; convex: the convex weights alone. The
    /// ridge and the carried shares are chosen by leave-one-person-out on the training cells.
    /// The convex weights are printed either way ("most like ...").
    #[arg(long, default_value = "habit", value_parser = style_parser())]
    pub style: StyleEstimate,
    /// Model file to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
#[expect(
    clippy::struct_excessive_bools,
    reason = "independent command-line switches"
)]
pub struct CrossvalArgs {
    /// Dataset folder (at least 3 persons, every person performing every type; with --cells,
    /// any grid that trains).
    pub data: PathBuf,
    /// Hold out only these persons (comma-separated; default: each in turn); with --cells,
    /// these cells, as PERSON/EXPRESSION.
    #[arg(long, value_delimiter = ',')]
    pub hold_out: Option<Vec<String>>,
    /// Leave one cell out instead of one person: score the missing-cell fills.
    #[arg(long)]
    pub cells: bool,
    /// With --hold-out: hold the listed persons (or, with --cells, cells) out together, in one
    /// fold (training as on a dataset that misses them all), instead of one at a time.
    #[arg(long, requires = "hold_out")]
    pub together: bool,
    /// Phase samples per sequence of the linear baseline (with --cells: of the mean baseline).
    #[arg(long, default_value_t = 64)]
    pub linear_samples: usize,
    /// What one unit of the data's positions is: m, cm or mm, as for `facegen train` (the
    /// errors are then also printed in mm).
    #[arg(long, value_parser = units_parser())]
    pub units: Option<Units>,
    // How each fold's model is trained.
    #[command(flatten)]
    pub train: TrainOptions,
    /// Where the model's style estimation (Eq. 17) measures its residual: in motion space
    /// (the GRBF Gram matrix over the cycle) or between raw coefficients.
    #[arg(long, value_enum, default_value_t = MetricArg::Motion)]
    pub metric: MetricArg,
    /// How the held-out person's style is estimated from their takes: offset, span, convex or
    /// habit, as for `facegen add-person --style`.
    #[arg(long, default_value = "habit", value_parser = style_parser())]
    pub style: StyleEstimate,
    /// Also predict each held-out person from k of their takes together, k = 1 .. types - 1
    /// (every set of k takes, or 20 drawn with a fixed seed): the k-takes curve.
    #[arg(long, conflicts_with = "cells")]
    pub curve: bool,
    /// Print JSON: folds (person, sequences with classification and transfers), overall, accuracy;
    /// with --cells: cells (person, expression, frames, fills, mean, floor), average, kept.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Model file.
    pub model: PathBuf,
    /// Folder for the figures (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Dataset the model was trained on: plot the real sequences' displacement instead of the
    /// model's reconstruction.
    #[arg(long)]
    pub data: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[allow(
    clippy::struct_excessive_bools,
    reason = "independent command-line switches"
)]
pub struct ViewArgs {
    /// Model file.
    pub model: PathBuf,
    // The mix to show (default: the first person performing the first expression type).
    #[command(flatten)]
    pub mix: MixArgs,
    /// Normalized time in [0, 1] to show (default: 0.5 offscreen; the window plays from 0).
    #[arg(long)]
    pub phase: Option<f64>,
    /// Leave the head still.
    #[arg(long)]
    pub no_head_motion: bool,
    /// Colour the face by displacement from its neutral position.
    #[arg(long)]
    pub colormap: bool,
    /// Draw the polygon edges.
    #[arg(long)]
    pub wireframe: bool,
    /// Camera magnification over the framing on open (1: the whole mesh in view).
    #[arg(long, default_value_t = 1.0)]
    pub zoom: f32,
    /// Render one frame offscreen (no window) and write it to this PNG file.
    #[arg(long, conflicts_with = "bench")]
    pub screenshot: Option<PathBuf>,
    /// Render offscreen and print the adapter, frame times, fps and compute time.
    #[arg(long)]
    pub bench: bool,
    /// Frames to time with --bench (default 300); in the window: close after this many frames
    /// and print the frame times (for scripted checks).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Image size of --screenshot and --bench, WIDTHxHEIGHT.
    #[allow(clippy::doc_markdown, reason = "--help text")]
    #[arg(long, default_value = "1280x720")]
    pub size: String,
    /// Samples per pixel of the face image, 1 or 4 (default: 4 on a GPU and for --screenshot,
    /// 1 on a software rasterizer).
    #[arg(long)]
    pub samples: Option<u32>,
    #[command(flatten)]
    pub rig: RigArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MetricArg {
    /// Motion over one cycle: tr(X^T G X) with G the Gram matrix of psi.
    Motion,
    /// Raw GRBF coefficients: tr(X^T X) (Eq. 17 taken literally).
    Coefficients,
}
