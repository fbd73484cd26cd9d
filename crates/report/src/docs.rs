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

use crate::markdown::Table;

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
        "a reproduce run with --settle: the last 100 training episodes' return, best method",
    ),
    (
        "reproduce-models",
        "a reproduce run's learned models: size, file and accuracy",
    ),
    (
        "reproduce-failures",
        "a reproduce run's paper methods per source: training failures and greedy return",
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
        let path = root.join(input.trim());
        let json = std::fs::read_to_string(&path)
            .map_err(|e| format!("line {}: cannot read {}: {e}", i + 1, path.display()))?;
        let json: Value = serde_json::from_str(&json)
            .map_err(|e| format!("line {}: {} is not JSON: {e}", i + 1, path.display()))?;
        let new = generate(generator, &json)
            .map_err(|e| format!("line {}: {generator} from {}: {e}", i + 1, path.display()))?;
        if new != old {
            stale.push(Stale {
                line: i + 1,
                generator: generator.to_string(),
            });
        }
        out.push_str(&new);
        out.push_str(END);
        out.push('\n');
    }
    Ok((out, stale))
}

/// The table `generator` writes from `input`.
pub fn generate(generator: &str, input: &Value) -> Result<String, String> {
    match generator {
        "reproduce-evaluation" => reproduce_evaluation(input),
        "reproduce-settling" => reproduce_settling(input),
        "reproduce-models" => reproduce_models(input),
        "reproduce-failures" => reproduce_failures(input),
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

fn field<'a>(v: &'a Value, key: &str) -> Result<&'a Value, String> {
    v.get(key).ok_or_else(|| format!("no field `{key}`"))
}

fn number(v: &Value, key: &str) -> Result<f64, String> {
    field(v, key)?
        .as_f64()
        .ok_or_else(|| format!("`{key}` is not a number"))
}

fn sizes(report: &Value) -> Result<&Vec<Value>, String> {
    field(report, "sizes")?
        .as_array()
        .ok_or_else(|| "`sizes` is not a list".into())
}

fn size_name(size: &Value) -> Result<&str, String> {
    field(size, "size")?
        .as_str()
        .ok_or_else(|| "a size's `size` is not text".into())
}

/// The method of `size` named `name`, if the run had it.
fn method<'a>(size: &'a Value, name: &str) -> Result<Option<&'a Value>, String> {
    Ok(field(size, "methods")?
        .as_array()
        .ok_or("`methods` is not a list")?
        .iter()
        .find(|m| m.get("method").and_then(Value::as_str) == Some(name)))
}

/// `mean ± std` of a summary (`{mean, std, n}`), to 2 decimals.
fn mean_std(summary: &Value) -> Result<String, String> {
    Ok(format!(
        "{:.2} ± {:.2}",
        number(summary, "mean")?,
        number(summary, "std")?
    ))
}

/// The best method's name on a source (`oracle`, `mlp`), settled after `settle` episodes.
fn best(source: &str, settle: Option<f64>) -> String {
    match settle {
        Some(tau) => format!("guided + sweeping 50 + vote + settle {tau} ({source}, adaptive)"),
        None => format!("guided + sweeping 50 + vote ({source}, adaptive)"),
    }
}

fn reproduce_evaluation(report: &Value) -> Result<String, String> {
    let mut table = Table::new([
        "Dimensions",
        "classic",
        "affordances (explore)",
        "affordances (shield)",
        "best (oracle)",
        "best (mlp)",
        "paper: classic",
        "paper: affordances",
    ]);
    for size in sizes(report)? {
        let mut row = vec![size_name(size)?.to_string()];
        for name in [
            "classic".to_string(),
            "affordances (explore)".into(),
            "affordances (shield)".into(),
            best("oracle", None),
            best("mlp", None),
        ] {
            row.push(match method(size, &name)? {
                Some(m) => mean_std(field(m, "evaluation")?)?,
                None => "—".into(),
            });
        }
        let paper = field(size, "paper_evaluation")?;
        for k in 0..2 {
            row.push(match paper.get(k).and_then(Value::as_array) {
                Some(p) => format!(
                    "{:.2} ± {:.2}",
                    p[0].as_f64().unwrap_or(f64::NAN),
                    p[1].as_f64().unwrap_or(f64::NAN)
                ),
                None => "—".into(),
            });
        }
        table.row(row);
    }
    Ok(table.render())
}

/// `x` without decimals when it is whole, else to one.
fn whole_or_tenth(x: f64) -> String {
    match (x - x.round()).abs() < 0.05 {
        true => format!("{x:.0}"),
        false => format!("{x:.1}"),
    }
}

/// The greedy return of a route of `steps` steps: −0.01 a step, +1 at the last.
fn route_return(steps: f64) -> f64 {
    1.0 - 0.01 * (steps - 1.0)
}

fn reproduce_settling(report: &Value) -> Result<String, String> {
    let tau = number(field(report, "config")?, "settle")
        .map_err(|_| "the run was made without --settle".to_string())?;
    let optima: Vec<(String, Option<f64>)> = field(report, "table_iii")?
        .as_array()
        .ok_or("`table_iii` is not a list")?
        .iter()
        .map(|r| {
            let size = r.get("size").and_then(Value::as_str).unwrap_or("");
            (size.to_string(), r.get("optimum").and_then(Value::as_f64))
        })
        .collect();
    let mut table = Table::new([
        "size".to_string(),
        "optimum".into(),
        "best".into(),
        format!("best + settle {tau}"),
        "greedy return with settling".into(),
        "seeds solved".into(),
    ]);
    for size in sizes(report)? {
        let name = size_name(size)?;
        let optimum = optima
            .iter()
            .find(|(s, _)| s == name)
            .and_then(|(_, o)| *o)
            .map_or("—".into(), |steps| format!("{:.2}", route_return(steps)));
        // Oracle | MLP, each cell.
        let pair = |settle: Option<f64>, what: &dyn Fn(&Value) -> Result<String, String>| {
            let cells = ["oracle", "mlp"]
                .iter()
                .map(|source| match method(size, &best(source, settle))? {
                    Some(m) => what(m),
                    None => Ok("—".to_string()),
                })
                .collect::<Result<Vec<_>, String>>()?;
            Ok::<String, String>(cells.join(" \\| "))
        };
        let last_100 = |m: &Value| {
            Ok(format!(
                "{:.2}",
                number(field(m, "last_100_return")?, "mean")?
            ))
        };
        let greedy = |m: &Value| Ok(format!("{:.2}", number(field(m, "evaluation")?, "mean")?));
        let solved = |m: &Value| Ok(format!("{}", number(m, "seeds_solved")?));
        table.row([
            name.to_string(),
            optimum,
            pair(None, &last_100)?,
            format!("**{}**", pair(Some(tau), &last_100)?),
            pair(Some(tau), &greedy)?,
            pair(Some(tau), &solved)?,
        ]);
    }
    Ok(table.render())
}

fn reproduce_models(report: &Value) -> Result<String, String> {
    let mut table = Table::new([
        "table",
        "model",
        "parameters",
        "file",
        "dataset rows",
        "held-out accuracy",
        "precision",
        "recall",
        "all states: accuracy",
        "precision",
        "recall",
    ]);
    let config = field(report, "config")?;
    let learned = field(config, "learned")?
        .as_array()
        .ok_or("`config.learned` is not a list")?;
    let percent = |v: &Value, k: usize| {
        v.get(k)
            .and_then(Value::as_f64)
            .map_or("—".into(), |x| format!("{:.1}%", 100.0 * x))
    };
    for (i, size) in sizes(report)?.iter().enumerate() {
        for kind in learned {
            let name = field(kind, "kind")?.as_str().unwrap_or("");
            let Some(model) = field(kind, "models")?.get(i).filter(|m| !m.is_null()) else {
                continue;
            };
            let (held, all) = (field(model, "held_out")?, field(model, "all_states")?);
            table.row([
                size_name(size)?.to_string(),
                name.to_string(),
                crate::thousands(number(model, "parameters")? as u64),
                format!("{:.0} kB", number(model, "file_bytes")? / 1e3),
                crate::thousands(number(model, "dataset_rows")? as u64),
                percent(held, 0),
                percent(held, 1),
                percent(held, 2),
                percent(all, 0),
                percent(all, 1),
                percent(all, 2),
            ]);
        }
    }
    Ok(table.render())
}

/// Training failures per run and greedy return of the paper's methods on each source, for the
/// sizes a learned model was trained on.
fn reproduce_failures(report: &Value) -> Result<String, String> {
    let columns = [
        ("classic", "classic"),
        ("oracle (explore)", "affordances (explore)"),
        ("oracle (shield)", "affordances (shield)"),
        ("mlp (explore)", "mlp (explore)"),
        ("mlp (shield)", "mlp (shield)"),
        ("transformer (explore)", "transformer (explore)"),
        ("transformer (shield)", "transformer (shield)"),
    ];
    let accuracy = number(field(report, "config")?, "accuracy")?;
    let mut table = Table::new(
        std::iter::once("table".to_string()).chain(
            columns
                .iter()
                .map(|(c, _)| c.replace("oracle", &format!("oracle {:.0}%", 100.0 * accuracy))),
        ),
    );
    for size in sizes(report)? {
        if method(size, "mlp (explore)")?.is_none() {
            continue;
        }
        let mut row = vec![size_name(size)?.to_string()];
        for (_, name) in columns {
            row.push(match method(size, name)? {
                Some(m) => {
                    let failures = number(field(m, "training_failures")?, "mean")?;
                    let greedy = field(m, "evaluation")?;
                    let (mean, std) = (number(greedy, "mean")?, number(greedy, "std")?);
                    let greedy = match std < 0.005 {
                        true => format!("{mean:.2}"),
                        false => format!("{mean:.2} ± {std:.2}"),
                    };
                    format!("{}, {greedy}", whole_or_tenth(failures))
                }
                None => "—".into(),
            });
        }
        table.row(row);
    }
    Ok(table.render())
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
                     "seeds_solved": 10},
                    {"method": "guided + sweeping 50 + vote + settle 150 (oracle, adaptive)",
                     "evaluation": {"mean": 0.85, "std": 0.01}, "last_100_return": {"mean": 0.849},
                     "seeds_solved": 10}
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
        let table = generate("reproduce-evaluation", &report()).unwrap();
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
        let table = generate("reproduce-settling", &report()).unwrap();
        assert!(
            table.contains("| 3x1 | 0.86 | 0.83 \\| — | **0.85 \\| —** | 0.85 \\| — | 10 \\| — |"),
            "{table}"
        );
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
    fn a_bad_marker_names_its_line() {
        let dir = std::env::temp_dir();
        let err = regenerate("a\n<!-- generated: reproduce-evaluation -->\n", &dir).unwrap_err();
        assert!(
            err.starts_with("line 2: the marker names no input"),
            "{err}"
        );
        let err = regenerate("<!-- generated: nope x.json -->\n| a |\n", &dir).unwrap_err();
        assert!(err.contains("has no `<!-- end generated -->`"), "{err}");
        let err = generate("nope", &report()).unwrap_err();
        assert!(err.contains("unknown generator `nope`"), "{err}");
    }
}
