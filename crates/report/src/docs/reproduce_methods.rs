//! A reproduce run's methods, every one its report has (a physics sweep's camera column
//! among them), per size: what training cost and what the greedy policy does.

use serde_json::Value;

use super::tables::{field, mean_std, number, size_name, sizes, whole_or_tenth};
use crate::markdown::Table;

pub(super) fn reproduce_methods(report: &Value) -> Result<String, String> {
    let mut table = Table::new([
        "size",
        "method",
        "training failures",
        "last-100 return",
        "greedy return",
        "greedy success",
        "seeds solved (greedy ≥ 0.7)",
    ]);
    for size in sizes(report)? {
        let methods = field(size, "methods")?
            .as_array()
            .ok_or("`methods` is not a list")?;
        for m in methods {
            let name = field(m, "method")?
                .as_str()
                .ok_or("a method's `method` is not text")?;
            let failures = field(m, "training_failures")?;
            table.row([
                size_name(size)?.to_string(),
                format!("`{name}`"),
                format!(
                    "{} ± {}",
                    whole_or_tenth(number(failures, "mean")?),
                    whole_or_tenth(number(failures, "std")?)
                ),
                mean_std(field(m, "last_100_return")?)?,
                mean_std(field(m, "evaluation")?)?,
                format!("{:.0} %", 100.0 * number(m, "evaluation_success_rate")?),
                format!(
                    "{} of {}",
                    number(m, "seeds_solved")?,
                    number(failures, "n")?
                ),
            ]);
        }
    }
    Ok(table.render())
}
