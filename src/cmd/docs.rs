//! `tabletop docs`: the README's and the guide's tables of results and speeds, written from the
//! JSON the project's commands wrote (see `tabletop_report::docs`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use tabletop_report::docs::{GENERATORS, regenerate, runnable_examples, table_input};

use crate::output::write_atomic;

#[derive(Args)]
pub struct DocsArgs {
    #[command(subcommand)]
    command: DocsCommand,
}

#[derive(Subcommand)]
enum DocsCommand {
    /// Write every generated table of the pages again from its input (the README and the guide's
    /// pages by default), or with --check only say which differ (exit 1).
    Tables(TablesArgs),
    /// Keep a `reproduce` run's report.json as a table input: without its training curves.
    Input(InputArgs),
    /// The examples the pages mark as runnable (a fence `LANGUAGE runnable`), as JSON: what the
    /// tests run.
    Examples(ExamplesArgs),
}

#[derive(Args)]
struct ExamplesArgs {
    /// Markdown pages; by default README.md and every page under docs/src.
    pages: Vec<PathBuf>,
    /// Only the examples in this language (`sh`, `python`).
    #[arg(long)]
    language: Option<String>,
    #[arg(long, default_value = ".")]
    root: PathBuf,
}

#[derive(Args)]
struct TablesArgs {
    /// Markdown pages; by default README.md and every page under docs/src.
    pages: Vec<PathBuf>,
    /// Change nothing: name each table that differs from what its input gives, and exit 1.
    #[arg(long)]
    check: bool,
    /// The folder the markers' input paths are relative to.
    #[arg(long, default_value = ".")]
    root: PathBuf,
}

#[derive(Args)]
struct InputArgs {
    /// A `tabletop reproduce` run's report.json.
    #[arg(long)]
    from: PathBuf,
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: DocsArgs) -> Result<()> {
    match args.command {
        DocsCommand::Tables(args) => tables(args),
        DocsCommand::Input(args) => input(args),
        DocsCommand::Examples(args) => examples(args),
    }
}

/// README.md and the guide's pages under `root`.
fn default_pages(root: &Path) -> Result<Vec<PathBuf>> {
    let mut pages = vec![root.join("README.md")];
    let src = root.join("docs/src");
    if src.is_dir() {
        let mut guide: Vec<PathBuf> = std::fs::read_dir(&src)
            .with_context(|| format!("cannot list {}", src.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "md"))
            .collect();
        guide.sort();
        pages.extend(guide);
    }
    Ok(pages)
}

fn tables(args: TablesArgs) -> Result<()> {
    let pages = match args.pages.is_empty() {
        true => default_pages(&args.root)?,
        false => args.pages,
    };
    let mut stale_pages = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page)
            .with_context(|| format!("cannot read {}", page.display()))?;
        let (new, stale) = regenerate(&text, &args.root).map_err(|e| {
            let known: Vec<&str> = GENERATORS.iter().map(|(n, _)| *n).collect();
            anyhow::anyhow!("{}: {e} (generators: {})", page.display(), known.join(", "))
        })?;
        for s in &stale {
            let verb = if args.check {
                "differs from"
            } else {
                "written again from"
            };
            eprintln!(
                "{}:{}: the {} table {verb} its input",
                page.display(),
                s.line,
                s.generator
            );
        }
        if !stale.is_empty() {
            stale_pages += 1;
            if !args.check {
                write_atomic(page, new.as_bytes())?;
            }
        }
    }
    if args.check && stale_pages > 0 {
        eprintln!("run `tabletop docs tables` to write them from their inputs");
        std::process::exit(1);
    }
    Ok(())
}

fn input(args: InputArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.from)
        .with_context(|| format!("cannot read {}", args.from.display()))?;
    let report: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{} is not JSON", args.from.display()))?;
    if report.get("sizes").is_none() {
        bail!(
            "{} has no `sizes`: expected a `tabletop reproduce` run's report.json",
            args.from.display()
        );
    }
    let mut out = serde_json::to_string_pretty(&table_input(report))?;
    out.push('\n');
    write_atomic(&args.out, out.as_bytes())
}

fn examples(args: ExamplesArgs) -> Result<()> {
    let pages = match args.pages.is_empty() {
        true => default_pages(&args.root)?,
        false => args.pages,
    };
    let mut out = Vec::new();
    for page in &pages {
        let text = std::fs::read_to_string(page)
            .with_context(|| format!("cannot read {}", page.display()))?;
        for e in runnable_examples(&text) {
            if args.language.as_ref().is_none_or(|l| *l == e.language) {
                out.push(serde_json::json!({
                    "page": page.display().to_string(),
                    "line": e.line,
                    "language": e.language,
                    "code": e.code,
                }));
            }
        }
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
