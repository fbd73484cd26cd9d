//! The README and the guide cannot drift from the code: their generated tables equal what
//! `tabletop docs tables` writes from the committed inputs, and every shell example they mark
//! runnable runs (the Python ones run in the pytest suite). Each check is itself shown to fail.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use tabletop_report::docs::runnable_examples;

const BIN: &str = env!("CARGO_BIN_EXE_tabletop");

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tabletop(args: &[&str], dir: &Path) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// The README and every page of the guide.
fn pages() -> Vec<PathBuf> {
    let mut pages = vec![root().join("README.md")];
    let mut guide: Vec<PathBuf> = std::fs::read_dir(root().join("docs/src"))
        .expect("docs/src")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    guide.sort();
    pages.extend(guide);
    pages
}

#[test]
fn the_committed_tables_are_what_their_inputs_give() {
    let out = tabletop(&["docs", "tables", "--check"], root());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_number_changed_by_hand_fails_the_check() {
    let dir = tempfile::tempdir().unwrap();
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme.find("<!-- generated: ").expect("a generated table");
    let row = start + readme[start..].find("\n| 3x1 | ").expect("a 3x1 row") + 1;
    let end = row + readme[row..].find('\n').unwrap();
    let edited_row = readme[row..end].replacen("0.", "0.9", 1);
    assert_ne!(edited_row, readme[row..end]);
    let edited = format!("{}{}{}", &readme[..row], edited_row, &readme[end..]);
    let page = dir.path().join("README.md");
    std::fs::write(&page, &edited).unwrap();
    let root_arg = root().display().to_string();
    let page_arg = page.display().to_string();
    let out = tabletop(
        &["docs", "tables", "--check", "--root", &root_arg, &page_arg],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let line = readme[..start].lines().count() + 1;
    assert!(
        stderr.contains(&format!(
            "{page_arg}:{line}: the reproduce-evaluation table differs"
        )),
        "{stderr}"
    );
    // Without --check it is written back from its input.
    let out = tabletop(
        &["docs", "tables", "--root", &root_arg, &page_arg],
        dir.path(),
    );
    assert!(out.status.success());
    assert_eq!(std::fs::read_to_string(&page).unwrap(), readme);
}

/// Runs a shell example in a scratch folder that holds the repository's inputs (scenes, arms,
/// assets, the guide, the Python package) and `tabletop` on the PATH; the error names the page
/// and line.
fn run_shell(page: &Path, line: usize, code: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    for input in ["scenes", "urdf", "assets", "docs", "python"] {
        std::os::unix::fs::symlink(root().join(input), dir.path().join(input)).unwrap();
    }
    let bin_dir = Path::new(BIN).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let out = Command::new("bash")
        .args(["-euo", "pipefail", "-c", code])
        .current_dir(dir.path())
        .env("PATH", path)
        .output()
        .unwrap();
    match out.status.success() {
        true => Ok(()),
        false => Err(format!(
            "{}:{line}: the example failed ({}): {}",
            page.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr)
        )),
    }
}

#[test]
fn every_runnable_shell_example_runs() {
    let mut ran = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for example in runnable_examples(&text) {
            if example.language == "sh" {
                run_shell(&page, example.line, &example.code).unwrap_or_else(|e| panic!("{e}"));
                ran += 1;
            }
        }
    }
    assert!(ran > 0, "the README's tour is runnable");
}

#[test]
fn a_broken_example_fails() {
    let page = "# x\n\n```sh runnable\ntabletop states --sizes 3x1\ntabletop trian --scene scenes/3x1.toml\n```\n";
    let examples = runnable_examples(page);
    assert_eq!(examples.len(), 1);
    let err = run_shell(Path::new("page.md"), examples[0].line, &examples[0].code).unwrap_err();
    assert!(err.starts_with("page.md:3: the example failed"), "{err}");
    assert!(err.contains("trian"), "{err}");
}

/// The relative links of a Markdown page: `](target)` whose target is not a URL or an anchor.
fn relative_links(text: &str) -> Vec<String> {
    text.match_indices("](")
        .filter_map(|(i, _)| {
            let rest = &text[i + 2..];
            let target = &rest[..rest.find(')')?];
            let target = target.split('#').next().unwrap_or("");
            (!target.is_empty() && !target.contains("://")).then(|| target.to_string())
        })
        .collect()
}

#[test]
fn every_page_is_in_the_guide_and_every_link_leads_somewhere() {
    let src = root().join("docs/src");
    let summary = std::fs::read_to_string(src.join("SUMMARY.md")).unwrap();
    let listed = relative_links(&summary);
    for page in pages().iter().skip(1) {
        let name = page.file_name().unwrap().to_str().unwrap();
        assert!(
            name == "SUMMARY.md" || listed.iter().any(|l| l == name),
            "docs/src/{name} is not in SUMMARY.md"
        );
    }
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for link in relative_links(&text) {
            let target = page.parent().unwrap().join(&link);
            assert!(
                target.exists(),
                "{}: the link to {link} leads nowhere",
                page.display()
            );
        }
    }
}

/// The inputs that are quick to make again are made again: the committed JSON is what the
/// code gives now, so a change of the physics shows in the guide's tables.
#[test]
fn the_quick_inputs_are_what_the_code_gives_now() {
    let examples = Path::new(BIN).parent().unwrap().join("examples");
    let thresholds = Command::new(examples.join("thresholds"))
        .arg("--json")
        .output()
        .expect("the thresholds example is built with the tests");
    assert!(thresholds.status.success());
    let committed =
        std::fs::read_to_string(root().join("docs/data/breakage-thresholds.json")).unwrap();
    assert_eq!(String::from_utf8_lossy(&thresholds.stdout), committed);
    for scene in ["3x1", "3x1-varied", "3x1-hard"] {
        let scene_arg = format!("scenes/{scene}.toml");
        let out = tabletop(
            &[
                "check",
                "--scene",
                &scene_arg,
                "--samples",
                "2000",
                "--json",
            ],
            root(),
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let committed =
            std::fs::read_to_string(root().join(format!("docs/data/check-{scene}.json"))).unwrap();
        assert_eq!(
            String::from_utf8_lossy(&out.stdout),
            committed,
            "docs/data/check-{scene}.json"
        );
    }
}
