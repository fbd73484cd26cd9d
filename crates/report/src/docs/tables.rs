//! The generators: each writes one kind of table from the JSON a command wrote.

use std::path::Path;

use serde_json::Value;

use tabletop_grid::route_return;
use tabletop_learn::{AffordanceSpec, MeanStd, Method, Mode};

use crate::markdown::Table;
use crate::report_markdown::{ModelFigures, models_table};

pub(super) fn field<'a>(v: &'a Value, key: &str) -> Result<&'a Value, String> {
    v.get(key).ok_or_else(|| format!("no field `{key}`"))
}

pub(super) fn number(v: &Value, key: &str) -> Result<f64, String> {
    field(v, key)?
        .as_f64()
        .ok_or_else(|| format!("`{key}` is not a number"))
}

pub(super) fn sizes(report: &Value) -> Result<&Vec<Value>, String> {
    field(report, "sizes")?
        .as_array()
        .ok_or_else(|| "`sizes` is not a list".into())
}

pub(super) fn size_name(size: &Value) -> Result<&str, String> {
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

/// `mean ± std` of a summary (`{mean, std, n}`), as the report writes it.
pub(super) fn mean_std(summary: &Value) -> Result<String, String> {
    let (mean, std) = (number(summary, "mean")?, number(summary, "std")?);
    Ok(MeanStd { mean, std, n: 0 }.to_string())
}

/// The best method's name on a source (`oracle`, `mlp`), settled after `settle` episodes: its
/// report label.
fn best(source: &str, settle: Option<f64>) -> String {
    let affordances = match source {
        "oracle" => Method::oracle(0.9, Mode::Explore).affordances,
        kind => AffordanceSpec::Model {
            path: String::new(),
            kind: kind.into(),
            online: false,
            online_every: 0,
            table: None,
        },
    };
    match settle {
        Some(tau) => Method::settled(affordances, tau),
        None => Method::best(affordances),
    }
    .label()
}

pub(super) fn reproduce_evaluation(report: &Value) -> Result<String, String> {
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
                Some(p) => MeanStd {
                    mean: p[0].as_f64().unwrap_or(f64::NAN),
                    std: p[1].as_f64().unwrap_or(f64::NAN),
                    n: 0,
                }
                .to_string(),
                None => "—".into(),
            });
        }
        table.row(row);
    }
    Ok(table.render())
}

/// `x` without decimals when it is whole, else to one.
pub(super) fn whole_or_tenth(x: f64) -> String {
    match (x - x.round()).abs() < 0.05 {
        true => format!("{x:.0}"),
        false => format!("{x:.1}"),
    }
}

pub(super) fn reproduce_settling(report: &Value) -> Result<String, String> {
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
        format!("settled (τ = {tau})"),
        "greedy return, settled".into(),
        "seeds within 0.05 of it".into(),
        "training failures".into(),
        "collected reward, best → settled".into(),
    ]);
    for size in sizes(report)? {
        let name = size_name(size)?;
        let optimum = optima
            .iter()
            .find(|(s, _)| s == name)
            .and_then(|(_, o)| *o)
            .map_or("—".into(), |steps| {
                format!("{:.2}", route_return(steps as u32))
            });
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
        let solved = |m: &Value| Ok(format!("{}", number(m, "seeds_near_optimum")?));
        let failures = |m: &Value| {
            Ok(whole_or_tenth(number(
                field(m, "training_failures")?,
                "mean",
            )?))
        };
        let collected = |m: &Value| {
            Ok(format!(
                "{:.0}",
                number(field(m, "collected_reward")?, "mean")?
            ))
        };
        table.row([
            name.to_string(),
            optimum,
            pair(None, &last_100)?,
            format!("**{}**", pair(Some(tau), &last_100)?),
            pair(Some(tau), &greedy)?,
            pair(Some(tau), &solved)?,
            pair(Some(tau), &failures)?,
            format!(
                "{} → {}",
                pair(None, &collected)?,
                pair(Some(tau), &collected)?
            ),
        ]);
    }
    Ok(table.render())
}

pub(super) fn reproduce_models(report: &Value) -> Result<String, String> {
    let config = field(report, "config")?;
    let learned = field(config, "learned")?
        .as_array()
        .ok_or("`config.learned` is not a list")?;
    let triple = |v: &Value| -> Result<(f64, f64, f64), String> {
        let at = |k: usize| v.get(k).and_then(Value::as_f64).ok_or("not three numbers");
        Ok((at(0)?, at(1)?, at(2)?))
    };
    let mut rows = Vec::new();
    for (i, size) in sizes(report)?.iter().enumerate() {
        for kind in learned {
            let name = field(kind, "kind")?.as_str().unwrap_or("");
            let Some(model) = field(kind, "models")?.get(i).filter(|m| !m.is_null()) else {
                continue;
            };
            let figures = ModelFigures {
                parameters: number(model, "parameters")? as u64,
                file_bytes: number(model, "file_bytes")? as u64,
                dataset_rows: number(model, "dataset_rows")? as u64,
                held_out: triple(field(model, "held_out")?)?,
                all_states: triple(field(model, "all_states")?)?,
            };
            rows.push((size_name(size)?.to_string(), name.to_string(), figures));
        }
    }
    Ok(models_table(rows).render())
}

/// Training failures per run and greedy return of the paper's methods on each source, for the
/// sizes a learned model was trained on.
pub(super) fn reproduce_failures(report: &Value) -> Result<String, String> {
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

/// One row per `tabletop check --json` output: the scene, agreement overall and per kind of
/// action, and what the physics decided where it disagreed.
pub(super) fn check_agreement(checks: &[Value]) -> Result<String, String> {
    let mut table = Table::new([
        "scene",
        "trials",
        "agreement",
        "clean",
        "pick up",
        "put down",
        "moves",
        "what decided the disagreements",
    ]);
    for check in checks {
        let scene = field(check, "scene")?
            .as_str()
            .ok_or("`scene` is not text")?;
        let name = Path::new(scene)
            .file_stem()
            .map_or(scene.into(), |s| s.to_string_lossy().into_owned());
        let agreement = field(check, "agreement")?;
        let share = |counts: &[&Value]| -> Result<(f64, f64), String> {
            let (mut agree, mut trials) = (0.0, 0.0);
            for c in counts {
                agree += number(c, "agree")?;
                trials += number(c, "trials")?;
            }
            Ok((agree, trials))
        };
        let percent = |(agree, trials): (f64, f64)| match trials > 0.0 {
            true if agree == trials => "100 %".to_string(),
            true => format!("{:.2} %", 100.0 * agree / trials),
            false => "—".into(),
        };
        let by_action = field(agreement, "by_action")?;
        let kind = |names: &[&str]| -> Result<String, String> {
            let counts: Vec<&Value> = names.iter().filter_map(|n| by_action.get(*n)).collect();
            Ok(percent(share(&counts)?))
        };
        let total = share(&[field(agreement, "total")?])?;
        let mut reasons: Vec<(String, f64)> = field(check, "by_reason")?
            .as_object()
            .ok_or("`by_reason` is not a table")?
            .iter()
            .map(|(r, n)| (r.clone(), n.as_f64().unwrap_or(0.0)))
            .collect();
        reasons.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let reasons = match reasons.is_empty() {
            true => "—".to_string(),
            false => reasons
                .iter()
                .map(|(r, n)| format!("{r} {n}"))
                .collect::<Vec<_>>()
                .join(", "),
        };
        table.row([
            name,
            crate::thousands(total.1 as u64),
            percent(total),
            kind(&["clean"])?,
            kind(&["pick_up"])?,
            kind(&["put_down"])?,
            kind(&["go_left", "go_right", "go_up", "go_down"])?,
            reasons,
        ]);
    }
    Ok(table.render())
}

/// One row per scene of `tabletop train` runs' summary.json, their seeds side by side: greedy
/// success and return, training failures, the last 100 episodes' mean return.
pub(super) fn train_summaries(runs: &[Value]) -> Result<String, String> {
    summaries_by(runs, "scene", |run| {
        let scene = field(run, "scene")?.as_str().ok_or("`scene` is not text")?;
        Ok(Path::new(scene)
            .file_stem()
            .map_or(scene.into(), |s| s.to_string_lossy().into_owned()))
    })
}

/// `tabletop train` runs' summary.json, per method (its affordance source, say), in the order
/// the runs first name each: the same columns as [`train_summaries`].
pub(super) fn train_by_method(runs: &[Value]) -> Result<String, String> {
    summaries_by(runs, "method", |run| {
        Ok(format!(
            "`{}`",
            field(run, "method")?
                .as_str()
                .ok_or("`method` is not text")?
        ))
    })
}

/// Runs grouped by `key` (first seen, first row), one row per group with each run's figures.
fn summaries_by(
    runs: &[Value],
    key_name: &str,
    key: impl Fn(&Value) -> Result<String, String>,
) -> Result<String, String> {
    let mut scenes: Vec<(String, Vec<&Value>)> = Vec::new();
    for run in runs {
        let name = key(run)?;
        match scenes.iter_mut().find(|(n, _)| *n == name) {
            Some((_, runs)) => runs.push(run),
            None => scenes.push((name, vec![run])),
        }
    }
    let mut table = Table::new([
        key_name,
        "seeds",
        "greedy success",
        "greedy return",
        "training failures",
        "last-100 return",
    ]);
    for (name, runs) in scenes {
        let each = |what: &dyn Fn(&Value) -> Result<String, String>| {
            Ok::<String, String>(
                runs.iter()
                    .map(|r| what(r))
                    .collect::<Result<Vec<_>, String>>()?
                    .join(", "),
            )
        };
        let evaluation = |r: &Value| field(r, "evaluation").cloned();
        let training = |r: &Value| field(r, "training").cloned();
        table.row([
            name,
            each(&|r| Ok(format!("{}", number(r, "seed")?)))?,
            format!(
                "{} %",
                each(&|r| Ok(format!(
                    "{:.0}",
                    100.0 * number(&evaluation(r)?, "success_rate")?
                )))?
            ),
            each(&|r| {
                Ok(format!(
                    "{:.2}",
                    number(field(&evaluation(r)?, "returns")?, "mean")?
                ))
            })?,
            each(&|r| Ok(format!("{}", number(&training(r)?, "failures")?)))?,
            each(&|r| {
                Ok(format!(
                    "{:.2}",
                    number(&training(r)?, "mean_return_last_100")?
                ))
            })?,
        ]);
    }
    Ok(table.render())
}

/// `benchmarks/mujoco_camera_peer.py --json`: frames per second per size and image kind,
/// MuJoCo's beside ours on each thread count, with the ratios.
pub(super) fn camera_peer(peer: &Value) -> Result<String, String> {
    let version = field(peer, "mujoco_version")?.as_str().unwrap_or("?");
    let threads: Vec<u64> = field(peer, "threads")?
        .as_array()
        .ok_or("`threads` is not a list")?
        .iter()
        .filter_map(Value::as_u64)
        .collect();
    let mut header = vec![
        "size".to_string(),
        "image".into(),
        format!("MuJoCo {version}"),
    ];
    for n in &threads {
        let unit = if *n == 1 { "thread" } else { "threads" };
        header.push(format!("tabletop, {n} {unit}"));
        header.push("ratio".into());
    }
    let mut table = Table::new(header);
    for row in field(peer, "rows")?
        .as_array()
        .ok_or("`rows` is not a list")?
    {
        let image = match field(row, "image")?.as_str().unwrap_or("") {
            "rgb" => "RGB".to_string(),
            other => other.to_string(),
        };
        let mut cells = vec![
            format!("{}²", number(row, "size")?),
            image,
            crate::thousands(number(row, "mujoco")?.round() as u64),
        ];
        for n in &threads {
            cells.push(crate::thousands(
                number(row, &format!("tabletop_{n}_threads"))?.round() as u64,
            ));
            cells.push(format!(
                "{:.1}",
                number(row, &format!("ratio_{n}_threads"))?
            ));
        }
        table.row(cells);
    }
    Ok(table.render())
}

/// The robot's `thresholds` example, `--json`: per partner of the cup (the table, anything
/// else), its threshold and the peaks of the gentle and the damaging cases; a damaging case is
/// the partner's whose threshold it passes by most.
pub(super) fn breakage_thresholds(measured: &Value) -> Result<String, String> {
    let thresholds = field(measured, "thresholds")?;
    let (table_limit, others_limit) = (number(thresholds, "table")?, number(thresholds, "others")?);
    let cases = field(measured, "cases")?
        .as_array()
        .ok_or("`cases` is not a list")?;
    let mut table = Table::new(["partner", "threshold, N·s", "gentle", "damaging"]);
    for (partner, key, limit, other_limit) in [
        ("the table", "table", table_limit, others_limit),
        ("anything else", "others", others_limit, table_limit),
    ] {
        let other_key = if key == "table" { "others" } else { "table" };
        let mut gentle = Vec::new();
        let mut damaging = Vec::new();
        for case in cases {
            let name = field(case, "case")?.as_str().unwrap_or("");
            let peak = number(case, key)?;
            let cell = format!("{name} {peak:.3}");
            if field(case, "gentle")?.as_bool().unwrap_or(false) {
                gentle.push(cell);
            } else if peak / limit >= number(case, other_key)? / other_limit {
                damaging.push(cell);
            }
        }
        let join = |cells: Vec<String>| match cells.is_empty() {
            true => "—".to_string(),
            false => cells.join("; "),
        };
        table.row([
            partner.to_string(),
            format!("{}", limit as f32),
            join(gentle),
            join(damaging),
        ]);
    }
    Ok(table.render())
}

/// `scripts/fuzz.sh --json`: per target its executions, coverage and features in the run, the
/// crash inputs it left, and the inputs of crashes fixed before and kept as regressions.
pub(super) fn fuzz_summary(fuzz: &Value) -> Result<String, String> {
    let mut table = Table::new([
        "target",
        "executions",
        "coverage (edges)",
        "features",
        "crashes in this run",
        "crashes fixed before (kept)",
    ]);
    for target in field(fuzz, "targets")?
        .as_array()
        .ok_or("`targets` is not a list")?
    {
        let name = field(target, "target")?
            .as_str()
            .ok_or("a target's `target` is not a name")?;
        let count = |key| number(target, key).map(|x| crate::thousands(x as u64));
        table.row([
            format!("`{name}`"),
            count("executions")?,
            count("coverage")?,
            count("features")?,
            count("crashes")?,
            count("regressions")?,
        ]);
    }
    Ok(table.render())
}

/// `benchmarks/mujoco_peer.py --json` runs, one row each: the build, its steps per second with
/// the arm moving, MuJoCo's on the comparable scene in the same minutes, and the ratio.
pub(super) fn mujoco_peer(runs: &[Value]) -> Result<String, String> {
    let mut table = Table::new(["build", "tabletop, steps/s", "MuJoCo, steps/s", "ratio"]);
    for run in runs {
        let version = field(field(run, "mujoco")?, "version")?
            .as_str()
            .unwrap_or("?");
        table.row([
            field(run, "build")?
                .as_str()
                .unwrap_or("tabletop")
                .to_string(),
            crate::thousands(number(field(run, "tabletop")?, "steps_per_second")?.round() as u64),
            format!(
                "{} (MuJoCo {version})",
                crate::thousands(number(field(run, "mujoco")?, "steps_per_second")?.round() as u64)
            ),
            format!("{:.2}", number(run, "ratio")?),
        ]);
    }
    Ok(table.render())
}

/// `benchmarks/side_by_side.py --json`: per case the build before and after, best of the
/// interleaved repeats, and the ratio.
pub(super) fn side_by_side(measured: &Value) -> Result<String, String> {
    let mut table = Table::new(["case", "before", "after", "after / before"]);
    for row in field(measured, "rows")?
        .as_array()
        .ok_or("`rows` is not a list")?
    {
        let unit = field(row, "unit")?.as_str().unwrap_or("");
        let figure = |key| {
            number(row, key).map(|x| format!("{} {unit}", crate::thousands(x.round() as u64)))
        };
        table.row([
            field(row, "case")?.as_str().unwrap_or("?").to_string(),
            figure("before")?,
            figure("after")?,
            format!("{:.2}×", number(row, "ratio")?),
        ]);
    }
    Ok(table.render())
}
