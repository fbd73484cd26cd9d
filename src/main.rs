//! `tabletop`: train, evaluate and benchmark SARSA with contextual affordances on the paper's
//! table-cleaning task. A thin command line over the workspace's crates.

/// `println!` that ends the process quietly when stdout is closed (`tabletop states | head`).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut stdout = std::io::stdout().lock();
        if let Err(e) = writeln!(stdout, $($arg)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
            panic!("cannot write to stdout: {e}");
        }
    }};
}

mod cmd;
mod config;
mod progress;

use tabletop_runs::{backend, output, scene_file};

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "tabletop", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the paper's Table III: states and (state, action) pairs per table size.
    States(cmd::states::StatesArgs),
    /// Train SARSA on a scene and write the run to a folder.
    Train(cmd::train::TrainArgs),
    /// Play a trained policy greedily and report its returns.
    Eval(cmd::eval::EvalArgs),
    /// Write the paper's affordance dataset: one row per SARSA step.
    Dataset(cmd::dataset::DatasetArgs),
    /// Reproduce the paper: every table size × method × seed, with a report and figures.
    Reproduce(cmd::reproduce::ReproduceArgs),
    /// Measure speed: SARSA environment steps per second, or physics, single thread.
    Bench(cmd::bench::BenchArgs),
    /// Carry every action out in physics from sampled states and compare with the grid rules.
    Check(cmd::check::CheckArgs),
    /// Play a policy greedily in physics and record it for rerun's viewer.
    Record(cmd::record::RecordArgs),
    /// Write camera frames (RGB, depth, segmentation) of a scene or a policy's episode as PNG.
    Render(cmd::render::RenderArgs),
    /// Learned contextual affordances: train a model on a dataset, or evaluate one.
    Affordances(cmd::affordances::AffordancesArgs),
    /// The README's and the guide's tables of results and speeds, written from the JSON of runs
    /// and benches.
    Docs(cmd::docs::DocsArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("{}", one_line(&e.render().to_string()));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::States(args) => cmd::states::run(args),
        Command::Train(args) => cmd::train::run(args),
        Command::Eval(args) => cmd::eval::run(args),
        Command::Dataset(args) => cmd::dataset::run(args),
        Command::Reproduce(args) => cmd::reproduce::run(args),
        Command::Bench(args) => cmd::bench::run(args),
        Command::Check(args) => cmd::check::run(args),
        Command::Record(args) => cmd::record::run(args),
        Command::Render(args) => cmd::render::run(args),
        Command::Affordances(args) => cmd::affordances::run(args),
        Command::Docs(args) => cmd::docs::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&format!("{e:#}")));
            ExitCode::from(2)
        }
    }
}

/// Folds a message onto one line, dropping clap's usage hints.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more information")
        })
        .collect::<Vec<_>>()
        .join(" ")
}
