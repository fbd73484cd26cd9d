//! The learned-affordance tables: `tabletop affordances eval --json` of models on physical
//! datasets, each source scored row by row against what physically failed.

use serde_json::Value;

use super::tables::{field, number};
use crate::markdown::Table;

/// A part of a physical evaluation (`held_out_states`, …): its rows and physical failures.
fn rows_failed(part: &Value) -> Result<String, String> {
    let confusion = field(part, "confusion")?;
    let failed = number(confusion, "true_unsafe")? + number(confusion, "false_safe")?;
    Ok(format!(
        "{} rows, {} failed",
        crate::thousands(number(part, "rows")? as u64),
        crate::thousands(failed as u64)
    ))
}

/// Accuracy, precision and recall of "unsafe", in percent.
fn scores(part: &Value) -> Result<String, String> {
    Ok(format!(
        "{:.2} %, {:.1} %, {:.1} %",
        100.0 * number(part, "accuracy")?,
        100.0 * number(part, "precision")?,
        100.0 * number(part, "recall")?
    ))
}

/// The physical scores of an evaluation's source: the model's (first) or the rules'.
fn source(eval: &Value, rules: bool) -> Result<&Value, String> {
    let physical = field(eval, "physical")?
        .as_array()
        .ok_or("`physical` is not a list: not a physical dataset's evaluation")?;
    physical
        .iter()
        .find(|s| (field(s, "source").ok().and_then(Value::as_str) == Some("the rules")) == rules)
        .ok_or_else(|| match rules {
            true => "no scores of the rules".to_string(),
            false => "no scores of the model".to_string(),
        })
}

/// The model: its kind and what it reads.
fn model_name(eval: &Value) -> Result<String, String> {
    Ok(format!(
        "{}, {}",
        field(eval, "kind")?.as_str().unwrap_or("?"),
        field(eval, "reads")?.as_str().unwrap_or("?")
    ))
}

const PARTS: [(&str, &str); 3] = [
    ("held_out_states", "held-out states"),
    ("held_out_draws", "held-out draws"),
    ("training", "training rows"),
];

/// Several models evaluated on one dataset: the rules, then each model, on held-out states,
/// held-out draws and the training rows.
pub(super) fn affordance_sources(evals: &[Value]) -> Result<String, String> {
    let first = evals.first().ok_or("no evaluation")?;
    let rules = source(first, true)?;
    let mut header = vec!["source".to_string()];
    for (key, name) in PARTS {
        header.push(format!("{name} ({})", rows_failed(field(rules, key)?)?));
    }
    let mut table = Table::new(header);
    let row = |name: String, scored: &Value| -> Result<Vec<String>, String> {
        let mut cells = vec![name];
        for (key, _) in PARTS {
            cells.push(scores(field(scored, key)?)?);
        }
        Ok(cells)
    };
    table.row(row("the rules".into(), rules)?);
    for eval in evals {
        if field(eval, "data")? != field(first, "data")? {
            return Err("the evaluations are of different datasets".into());
        }
        let mut name = model_name(eval)?;
        // One model scored at several thresholds: its rows say at which.
        let model = field(eval, "model")?;
        let scored = |e: &&Value| e.get("model") == Some(model);
        if evals.iter().filter(scored).count() > 1 {
            name = format!("{name}, from {}", number(eval, "threshold")?);
        }
        table.row(row(name, source(eval, false)?)?);
    }
    Ok(table.render())
}

/// One model evaluated on several datasets (tables it was trained on and tables it never
/// saw): per dataset its held-out states, held-out draws and all its rows, the model beside
/// the rules, and on all rows how many of the steps where the rules are wrong the model flags.
pub(super) fn affordance_transfer(evals: &[Value]) -> Result<String, String> {
    let first = evals.first().ok_or("no evaluation")?;
    let model = model_name(first)?;
    let mut table = Table::new([
        "dataset".to_string(),
        "rows, failed".into(),
        model.clone(),
        "the rules".into(),
        "rules wrong: rows, the model flags".into(),
    ]);
    for eval in evals {
        if model_name(eval)? != model || field(eval, "model")? != field(first, "model")? {
            return Err("the evaluations are of different models".into());
        }
        let table_name = field(eval, "table")?.as_str().unwrap_or("?");
        let (ours, rules) = (source(eval, false)?, source(eval, true)?);
        for (key, name) in [
            ("held_out_states", "held-out states"),
            ("held_out_draws", "held-out draws"),
            ("all_rows", "all rows"),
        ] {
            let wrong = match key {
                "all_rows" => {
                    let flags = |part: &Value| {
                        Ok::<String, String>(format!(
                            "{}, {}",
                            number(part, "rows")?,
                            number(field(part, "confusion")?, "true_unsafe")?
                        ))
                    };
                    format!(
                        "{} (held out: {})",
                        flags(field(ours, "rules_wrong")?)?,
                        flags(field(ours, "rules_wrong_held_out")?)?
                    )
                }
                _ => String::new(),
            };
            table.row([
                format!("{table_name}, {name}"),
                rows_failed(field(ours, key)?)?,
                scores(field(ours, key)?)?,
                scores(field(rules, key)?)?,
                wrong,
            ]);
        }
    }
    Ok(table.render())
}

/// One model evaluated on several datasets of each table, pooled per table: each part's
/// confusions summed over the table's datasets, the model beside the rules, with the failures
/// each misses (a split of a few dozen failures per dataset is too small for a 99 % recall).
pub(super) fn affordance_pooled(evals: &[Value]) -> Result<String, String> {
    let first = evals.first().ok_or("no evaluation")?;
    let model = model_name(first)?;
    let mut tables: Vec<(String, Vec<&Value>)> = Vec::new();
    for eval in evals {
        if field(eval, "model")? != field(first, "model")?
            || number(eval, "threshold")? != number(first, "threshold")?
        {
            return Err("the evaluations are of different models or thresholds".into());
        }
        let data = field(eval, "data")?;
        if evals.iter().filter(|e| e.get("data") == Some(data)).count() > 1 {
            return Err(format!(
                "dataset {data} is listed twice: it would be counted twice"
            ));
        }
        let name = field(eval, "table")?.as_str().unwrap_or("?").to_string();
        match tables.iter_mut().find(|(t, _)| *t == name) {
            Some((_, list)) => list.push(eval),
            None => tables.push((name, vec![eval])),
        }
    }
    let mut table = Table::new([
        "table, datasets".to_string(),
        "rows of".into(),
        "rows, failed".into(),
        format!("{model}: accuracy, recall (missed)"),
        "the rules: accuracy, recall (missed)".into(),
    ]);
    for (name, list) in &tables {
        for (key, part) in PARTS {
            let mut cells = vec![format!("{name}, {}", list.len()), part.to_string()];
            for rules in [false, true] {
                let mut sum = [0.0; 4];
                for eval in list {
                    let confusion = field(field(source(eval, rules)?, key)?, "confusion")?;
                    for (total, name) in sum.iter_mut().zip([
                        "true_unsafe",
                        "false_unsafe",
                        "true_safe",
                        "false_safe",
                    ]) {
                        *total += number(confusion, name)?;
                    }
                }
                let [tu, fu, ts, fs] = sum;
                let rows = tu + fu + ts + fs;
                if !rules {
                    cells.push(format!(
                        "{} rows, {} failed",
                        crate::thousands(rows as u64),
                        crate::thousands((tu + fs) as u64)
                    ));
                }
                cells.push(format!(
                    "{:.2} %, {:.1} % ({})",
                    100.0 * (tu + ts) / rows.max(1.0),
                    100.0 * tu / (tu + fs).max(1.0),
                    fs as u64
                ));
            }
            table.row(cells);
        }
    }
    Ok(table.render())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(model: &str, threshold: f64, recall: f64) -> Value {
        let part = serde_json::json!({"rows": 100, "accuracy": 0.99, "precision": 0.5,
            "recall": recall, "confusion": {"true_unsafe": 4, "false_unsafe": 1,
            "true_safe": 95, "false_safe": 0}});
        let scored = |source: &str| {
            serde_json::json!({"source": source,
            "held_out_states": part, "held_out_draws": part, "training": part})
        };
        serde_json::json!({"model": model, "kind": "cnn", "reads": "front, depth",
            "data": "d", "threshold": threshold,
            "physical": [scored("cnn model"), scored("the rules")]})
    }

    #[test]
    fn one_model_at_several_thresholds_gets_a_row_for_each() {
        let evals = [
            eval("a", 0.28, 0.9),
            eval("a", 0.05, 1.0),
            eval("b", 0.5, 0.8),
        ];
        let table = affordance_sources(&evals).unwrap();
        assert!(
            table.contains("| cnn, front, depth, from 0.28 |"),
            "{table}"
        );
        assert!(
            table.contains("| cnn, front, depth, from 0.05 |"),
            "{table}"
        );
        // A model scored once keeps its plain name.
        assert!(table.contains("| cnn, front, depth | "), "{table}");
    }

    #[test]
    fn datasets_of_a_table_are_pooled_by_their_confusions() {
        let mut on_3x1 = eval("a", 0.16, 1.0);
        on_3x1["table"] = "3x1".into();
        let mut other = on_3x1.clone();
        other["data"] = "e".into();
        other["physical"][0]["held_out_states"]["confusion"] = serde_json::json!({"true_unsafe": 3, "false_unsafe": 0, "true_safe": 96,
            "false_safe": 1});
        let mut on_2x2 = on_3x1.clone();
        on_2x2["table"] = "2x2".into();
        on_2x2["data"] = "f".into();
        let table = affordance_pooled(&[on_3x1.clone(), other, on_2x2]).unwrap();
        // 3x1's held-out states: 4 + 3 of 8 failures flagged, 198 of 200 rows right.
        assert!(
            table.contains("| 3x1, 2 | held-out states | 200 rows, 8 failed | 99.00 %, 87.5 % (1) | 99.00 %, 100.0 % (0) |"),
            "{table}"
        );
        assert!(
            table.contains("| 2x2, 1 | training rows | 100 rows, 4 failed |"),
            "{table}"
        );
        let mut other_model = on_3x1.clone();
        other_model["model"] = "b".into();
        other_model["data"] = "g".into();
        assert!(affordance_pooled(&[on_3x1.clone(), other_model]).is_err());
        assert!(affordance_pooled(&[on_3x1.clone(), on_3x1]).is_err());
    }
}
