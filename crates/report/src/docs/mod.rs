//! The tables of results and speeds in the README and the guide, written from the project's own
//! outputs rather than by hand: each sits between two markers that name its generator and its
//! input, a JSON file a command wrote (a `reproduce` run's `report.json`, a bench's `--json`),
//! kept in the repository; [`regenerate`] writes every table again, and a table that differs
//! from what its input gives is stale (edited by hand, or its input changed since).
//!
//! ```text
//! <!-- generated: reproduce-evaluation docs/data/reproduce.json -->
//! | Dimensions | classic | … |
//! <!-- end generated -->
//! ```

use std::path::Path;

use serde_json::Value;

use affordance_tables::{affordance_pooled, affordance_sources, affordance_transfer};
use reproduce_methods::reproduce_methods;
use tables::{
    breakage_thresholds, camera_peer, check_agreement, fuzz_summary, mujoco_peer,
    reproduce_evaluation, reproduce_failures, reproduce_models, reproduce_settling, side_by_side,
    train_by_method, train_summaries,
};

mod affordance_tables;
mod reproduce_methods;
mod tables;

const START: &str = "<!-- generated: ";
const END: &str = "<!-- end generated -->";

/// The generators a marker may name, with what each writes.
pub const GENERATORS: &[(&str, &str)] = &[
    (
        "reproduce-evaluation",
        "a reproduce run's greedy returns per size, beside the paper's",
    ),
    (
        "reproduce-settling",
        "a reproduce run with --settle: the last 100 training episodes' return, best and settled methods",
    ),
    (
        "reproduce-models",
        "a reproduce run's learned models: size, file and accuracy",
    ),
    (
        "reproduce-failures",
        "a reproduce run's paper methods per source: training failures and greedy return",
    ),
    (
        "reproduce-methods",
        "a reproduce run's every method per size: failures, last-100 and greedy returns, seeds solved",
    ),
    (
        "check-agreement",
        "`tabletop check --json` of several scenes: agreement with the rules per action kind",
    ),
    (
        "camera-peer",
        "`benchmarks/mujoco_camera_peer.py --json`: frames/s beside MuJoCo's renderer",
    ),
    (
        "breakage-thresholds",
        "the robot's thresholds example, --json: the cup's peak impulses against the thresholds",
    ),
    (
        "mujoco-peer",
        "`benchmarks/mujoco_peer.py --json` runs: steps/s beside MuJoCo's, one row per build",
    ),
    (
        "side-by-side",
        "`benchmarks/side_by_side.py --json`: two builds' physics and primitives rates",
    ),
    (
        "affordance-sources",
        "`affordances eval --json` of several models on one physical dataset, beside the rules",
    ),
    (
        "affordance-transfer",
        "`affordances eval --json` of one model on several physical datasets, beside the rules",
    ),
    (
        "affordance-pooled",
        "`affordances eval --json` of one model on several physical datasets of each table, pooled per table",
    ),
    (
        "fuzz-summary",
        "`scripts/fuzz.sh --json`: per target its executions, coverage and crashes",
    ),
    (
        "train-by-method",
        "`tabletop train` runs' summary.json, per method: greedy success and return, failures",
    ),
    (
        "train-summaries",
        "`tabletop train` runs' summary.json, per scene: greedy success and return, failures",
    ),
];

/// A generated table that differs from what its input gives.
#[derive(Debug, PartialEq)]
pub struct Stale {
    /// The marker's line (from 1).
    pub line: usize,
    pub generator: String,
}

/// `text` with every generated table written again from its input (paths relative to `root`);
/// an error names the line and what is wrong with its marker or input.
pub fn regenerate(text: &str, root: &Path) -> Result<(String, Vec<Stale>), String> {
    let mut out = String::with_capacity(text.len());
    let mut stale = Vec::new();
    let mut lines = text.split_inclusive('\n').enumerate();
    while let Some((i, line)) = lines.next() {
        out.push_str(line);
        let Some(spec) = line.trim().strip_prefix(START) else {
            continue;
        };
        let spec = spec
            .strip_suffix("-->")
            .ok_or_else(|| format!("line {}: the marker does not end with `-->`", i + 1))?;
        let (generator, input) = spec.trim().split_once(' ').ok_or_else(|| {
            format!(
                "line {}: the marker names no input: expected `{START}GENERATOR FILE -->`",
                i + 1
            )
        })?;
        let mut old = String::new();
        let closed = lines.by_ref().any(|(_, l)| {
            let end = l.trim() == END;
            if !end {
                old.push_str(l);
            }
            end
        });
        if !closed {
            return Err(format!("line {}: the table has no `{END}`", i + 1));
        }
        let inputs = input
            .trim()
            .split(',')
            .map(|input| {
                let path = root.join(input);
                let json = std::fs::read_to_string(&path)
                    .map_err(|e| format!("line {}: cannot read {}: {e}", i + 1, path.display()))?;
                serde_json::from_str(&json)
                    .map_err(|e| format!("line {}: {} is not JSON: {e}", i + 1, path.display()))
            })
            .collect::<Result<Vec<Value>, String>>()?;
        let new = generate(generator, &inputs)
            .map_err(|e| format!("line {}: {generator} from {}: {e}", i + 1, input.trim()))?;
        // A table inside a list item keeps the marker's indentation.
        let indent = &line[..line.len() - line.trim_start().len()];
        let new: String = new.lines().map(|l| format!("{indent}{l}\n")).collect();
        if new != old {
            stale.push(Stale {
                line: i + 1,
                generator: generator.to_string(),
            });
        }
        out.push_str(&new);
        out.push_str(indent);
        out.push_str(END);
        out.push('\n');
    }
    Ok((out, stale))
}

/// The table `generator` writes from its inputs (one, or for a table of several runs, one per
/// row: the marker's files, comma-separated).
pub fn generate(generator: &str, inputs: &[Value]) -> Result<String, String> {
    match generator {
        "check-agreement" => return check_agreement(inputs),
        "train-summaries" => return train_summaries(inputs),
        "train-by-method" => return train_by_method(inputs),
        "mujoco-peer" => return mujoco_peer(inputs),
        "affordance-sources" => return affordance_sources(inputs),
        "affordance-transfer" => return affordance_transfer(inputs),
        "affordance-pooled" => return affordance_pooled(inputs),
        _ => {}
    }
    let [input] = inputs else {
        return Err(format!("{generator} takes one input, not {}", inputs.len()));
    };
    match generator {
        "reproduce-evaluation" => reproduce_evaluation(input),
        "reproduce-settling" => reproduce_settling(input),
        "reproduce-models" => reproduce_models(input),
        "reproduce-failures" => reproduce_failures(input),
        "reproduce-methods" => reproduce_methods(input),
        "camera-peer" => camera_peer(input),
        "breakage-thresholds" => breakage_thresholds(input),
        "fuzz-summary" => fuzz_summary(input),
        "side-by-side" => side_by_side(input),
        other => Err(format!(
            "unknown generator `{other}`: expected one of {}",
            GENERATORS
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// A fenced example a page marks as runnable: its info string is `LANGUAGE runnable`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Example {
    /// The line of its opening fence (from 1).
    pub line: usize,
    pub language: String,
    pub code: String,
}

/// The runnable examples of a Markdown page, in order.
pub fn runnable_examples(text: &str) -> Vec<Example> {
    let mut out = Vec::new();
    let mut open: Option<(usize, String, String)> = None;
    for (i, line) in text.lines().enumerate() {
        let fence = line.trim_start().starts_with("```");
        match &mut open {
            Some((start, language, code)) if fence => {
                out.push(Example {
                    line: *start,
                    language: std::mem::take(language),
                    code: std::mem::take(code),
                });
                open = None;
            }
            Some((_, _, code)) => {
                code.push_str(line);
                code.push('\n');
            }
            None if fence => {
                let info: Vec<&str> = line.trim_start()[3..].split_whitespace().collect();
                if let [language, "runnable"] = info[..] {
                    open = Some((i + 1, language.to_string(), String::new()));
                } else {
                    // Another block: skip to its closing fence.
                    open = Some((0, String::new(), String::new()));
                }
            }
            None => {}
        }
    }
    out.retain(|e| e.line > 0);
    out
}

/// `report.json` without what no table reads (the per-episode training curves), so that it
/// can be kept in the repository.
pub fn table_input(mut report: Value) -> Value {
    if let Some(sizes) = report.get_mut("sizes").and_then(Value::as_array_mut) {
        for size in sizes {
            if let Some(methods) = size.get_mut("methods").and_then(Value::as_array_mut) {
                for method in methods.iter_mut().filter_map(Value::as_object_mut) {
                    method.remove("curve_mean");
                    method.remove("curve_std");
                }
            }
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report() -> Value {
        serde_json::json!({
            "config": {"settle": 150.0, "learned": []},
            "table_iii": [{"size": "3x1", "optimum": 15}],
            "sizes": [{
                "size": "3x1",
                "paper_evaluation": [[0.57, 0.69], [0.86, 0.06]],
                "methods": [
                    {"method": "classic", "evaluation": {"mean": -1.0, "std": 0.0}},
                    {"method": "guided + sweeping 50 + vote (oracle, adaptive)",
                     "evaluation": {"mean": 0.85, "std": 0.01}, "last_100_return": {"mean": 0.83},
                     "seeds_solved": 10, "training_failures": {"mean": 2.1},
                     "collected_reward": {"mean": 808.4}},
                    {"method": "guided + sweeping 50 + vote + failures by objects + objects model + settle 150 (oracle, adaptive)",
                     "evaluation": {"mean": 0.85, "std": 0.01}, "last_100_return": {"mean": 0.849},
                     "seeds_solved": 10, "seeds_near_optimum": 10, "training_failures": {"mean": 1.6},
                     "collected_reward": {"mean": 836.2}}
                ]
            }]
        })
    }

    fn page(table: &str) -> String {
        format!("before\n<!-- generated: reproduce-evaluation r.json -->\n{table}{END}\nafter\n")
    }

    #[test]
    fn writes_a_table_from_its_input_and_flags_one_edited_by_hand() {
        let dir = std::env::temp_dir().join(format!("tabletop-docs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("r.json"), report().to_string()).unwrap();
        let table = generate("reproduce-evaluation", &[report()]).unwrap();
        assert!(
            table.contains(
                "| 3x1 | -1.00 ± 0.00 | — | — | 0.85 ± 0.01 | — | 0.57 ± 0.69 | 0.86 ± 0.06 |"
            ),
            "{table}"
        );
        let (text, stale) = regenerate(&page(&table), &dir).unwrap();
        assert_eq!((text, stale), (page(&table), vec![]));
        // One number changed by hand is stale, and written back.
        let edited = table.replace("0.85 ± 0.01", "0.87 ± 0.01");
        let (text, stale) = regenerate(&page(&edited), &dir).unwrap();
        assert_eq!(text, page(&table));
        assert_eq!(
            stale,
            vec![Stale {
                line: 2,
                generator: "reproduce-evaluation".into()
            }]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_settling_table_gives_the_optimum_and_both_sources() {
        let table = generate("reproduce-settling", &[report()]).unwrap();
        assert!(
            table.contains(
                "| 3x1 | 0.86 | 0.83 \\| — | **0.85 \\| —** | 0.85 \\| — | 10 \\| — | 1.6 \\| — | 808 \\| — → 836 \\| — |"
            ),
            "{table}"
        );
    }

    #[test]
    fn the_methods_table_has_a_row_for_every_method_the_report_has() {
        let method = |name: &str, failures: f64, solved: u32| {
            serde_json::json!({
                "method": name, "training_failures": {"mean": failures, "std": 4.25, "n": 10},
                "last_100_return": {"mean": 0.65, "std": 0.03},
                "evaluation": {"mean": 0.78, "std": 0.0}, "evaluation_success_rate": 1.0,
                "seeds_solved": solved
            })
        };
        let report = serde_json::json!({"sizes": [{"size": "2x2", "methods": [
            method("classic", 399.1, 0),
            method("guided + sweeping 50 + vote (cnn, adaptive)", 8.0, 10)
        ]}]});
        let table = generate("reproduce-methods", &[report]).unwrap();
        for row in [
            "| 2x2 | `classic` | 399.1 ± 4.2 | 0.65 ± 0.03 | 0.78 ± 0.00 | 100 % | 0 of 10 |",
            "| 2x2 | `guided + sweeping 50 + vote (cnn, adaptive)` | 8 ± 4.2 | 0.65 ± 0.03 | 0.78 ± 0.00 | 100 % | 10 of 10 |",
        ] {
            assert!(table.contains(row), "{table}");
        }
    }

    #[test]
    fn finds_the_examples_marked_runnable_and_only_those() {
        let page = "# x\n```sh runnable\ntabletop states\n```\n```sh\nnot this\n```\n\n```python runnable\nimport tabletop\nprint(1)\n```\n";
        let examples = runnable_examples(page);
        assert_eq!(
            examples,
            vec![
                Example {
                    line: 2,
                    language: "sh".into(),
                    code: "tabletop states\n".into()
                },
                Example {
                    line: 9,
                    language: "python".into(),
                    code: "import tabletop\nprint(1)\n".into()
                },
            ]
        );
    }

    #[test]
    fn the_agreement_table_has_a_row_per_check() {
        let check = |scene: &str, agree: u32, reasons: Value| {
            serde_json::json!({
                "scene": scene,
                "agreement": {
                    "total": {"trials": 400, "agree": agree},
                    "by_action": {
                        "clean": {"trials": 100, "agree": 100 - (400 - agree)},
                        "pick_up": {"trials": 100, "agree": 100},
                        "put_down": {"trials": 100, "agree": 100},
                        "go_left": {"trials": 50, "agree": 50},
                        "go_right": {"trials": 50, "agree": 50}
                    }
                },
                "by_reason": reasons
            })
        };
        let table = generate(
            "check-agreement",
            &[
                check("scenes/3x1.toml", 400, serde_json::json!({})),
                check(
                    "scenes/3x1-varied.toml",
                    397,
                    serde_json::json!({"struck by the wrist": 1, "struck by the sponge": 2}),
                ),
            ],
        )
        .unwrap();
        assert!(
            table.contains("| 3x1 | 400 | 100 % | 100 % | 100 % | 100 % | 100 % | — |"),
            "{table}"
        );
        assert!(
            table.contains("| 3x1-varied | 400 | 99.25 % | 97.00 % | 100 % | 100 % | 100 % | struck by the sponge 2, struck by the wrist 1 |"),
            "{table}"
        );
        let err = generate("reproduce-evaluation", &[report(), report()]).unwrap_err();
        assert_eq!(err, "reproduce-evaluation takes one input, not 2");
    }

    #[test]
    fn a_bad_marker_names_its_line() {
        let dir = std::env::temp_dir();
        let err = regenerate("a\n<!-- generated: reproduce-evaluation -->\n", &dir).unwrap_err();
        assert!(
            err.starts_with("line 2: the marker names no input"),
            "{err}"
        );
        let err = regenerate("<!-- generated: nope x.json -->\n| a |\n", &dir).unwrap_err();
        assert!(err.contains("has no `<!-- end generated -->`"), "{err}");
        let err = generate("nope", &[report()]).unwrap_err();
        assert!(err.contains("unknown generator `nope`"), "{err}");
    }
}
