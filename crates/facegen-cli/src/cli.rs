//! Command-line arguments (clap derive). The `--help` text is the user's manual.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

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
    #[command(after_help = "Example:\n  facegen train data/ -o smiles.facegen\n\n\
Data layouts: <DATA>/<person>/<expression>/*.obj (one obj per frame), or \
<DATA>/<person>/<expression>.npy (frames x vertices x 3) with <DATA>/topology.obj, \
or a <DATA>/dataset.toml naming the sequences.")]
    Train(TrainArgs),
    /// Show what a model contains.
    #[command(after_help = "Example:\n  facegen info smiles.facegen --json")]
    Info(InfoArgs),
    /// Per-sequence reconstruction error of a model against a dataset.
    #[command(after_help = "Example:\n  facegen eval smiles.facegen data/ --json\n\n\
Sequences whose person or expression the model does not know are listed as skipped.")]
    Eval(EvalArgs),
    /// Synthesize a sequence for a mix of styles, expressions and geometries and write it.
    #[command(after_help = "Examples:\n  facegen export smiles.facegen --style alice=1 --expression soft_affection=1 -o out/\n  \
facegen export smiles.facegen --style alice=0.5,bruno=0.5 --expression soft_affection=0.75,devious_smirk=0.25 --format npy -o mix.npy\n  \
facegen export smiles.facegen --style chen=1 --expression soft_affection=1 --to-expression devious_smirk=1 -o transition/\n\n\
Weights are normalized to sum 1; names not given get weight 0.")]
    Export(ExportArgs),
    /// Train on the built-in demo data and export a few sequences.
    #[command(after_help = "Example:\n  facegen demo --out demo-out")]
    Demo(DemoArgs),
    /// Regenerate the built-in demo data (deterministic) into a folder.
    #[command(name = "demo-data", after_help = "Example:\n  facegen demo-data assets/demo")]
    DemoData(DemoDataArgs),
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Dataset folder.
    pub data: PathBuf,
    /// Model file to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Number of GRBF centres on the unit circle.
    #[arg(long)]
    pub centers: Option<usize>,
    /// GRBF kernel.
    #[arg(long, value_enum)]
    pub kernel: Option<KernelArg>,
    /// Ridge smoothing of the kernel coefficients (relative).
    #[arg(long)]
    pub smoothing: Option<f64>,
    /// Keep only this many style modes (default: all).
    #[arg(long)]
    pub style_rank: Option<usize>,
    /// Keep only this many expression modes (default: all).
    #[arg(long)]
    pub expression_rank: Option<usize>,
    /// Keep only this many coefficient modes (default: all).
    #[arg(long)]
    pub coefficient_rank: Option<usize>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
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
    /// Print JSON (keys include persons, expressions, vertices, faces, centers, ranks).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Model file.
    pub model: PathBuf,
    /// Dataset folder to compare with.
    pub data: PathBuf,
    /// Print JSON: {"sequences": [{"person", "expression", "mean_error", "max_error"}]}.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Model file.
    pub model: PathBuf,
    /// Style weights per person, NAME=W[,NAME=W...].
    #[arg(long)]
    pub style: String,
    /// Expression weights, NAME=W[,NAME=W...].
    #[arg(long)]
    pub expression: String,
    /// Geometry weights per person (default: the style weights).
    #[arg(long)]
    pub geometry: Option<String>,
    /// Blend the style to these weights over the sequence.
    #[arg(long)]
    pub to_style: Option<String>,
    /// Blend the expression to these weights over the sequence (Fig. 6).
    #[arg(long)]
    pub to_expression: Option<String>,
    /// Blend the geometry to these weights over the sequence (Eq. 18).
    #[arg(long)]
    pub to_geometry: Option<String>,
    /// Number of frames (default: the training frame counts blended by the mix).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Leave the head still (canonical frame) instead of synthesizing head motion.
    #[arg(long)]
    pub no_head_motion: bool,
    /// Output format (default: from the output's extension; a folder means obj).
    #[arg(long, value_enum)]
    pub format: Option<FormatArg>,
    /// Output: a folder for obj frames, a file for npy.
    #[arg(short, long)]
    pub output: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// One .obj per frame in a folder.
    Obj,
    /// One float32 array (frames, vertices, 3).
    Npy,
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
    /// Folder to write (npy layout: topology.obj and <person>/<expression>.npy).
    pub out: PathBuf,
}
