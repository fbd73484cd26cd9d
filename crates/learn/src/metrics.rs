//! Summaries of training and evaluation.

use serde::{Deserialize, Serialize};

use crate::episode::{EpisodeRecord, Outcome};

/// Mean and standard deviation (population, as NumPy's default) of a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
    pub n: usize,
}

impl MeanStd {
    pub fn of(values: &[f64]) -> MeanStd {
        let n = values.len();
        if n == 0 {
            return MeanStd {
                mean: f64::NAN,
                std: f64::NAN,
                n,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
        MeanStd {
            mean,
            std: var.sqrt(),
            n,
        }
    }
}

impl std::fmt::Display for MeanStd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.2} ± {:.2}", self.mean, self.std)
    }
}

/// The trailing moving average: element `i` is the mean of `values[i+1-window ..= i]` (fewer at
/// the start).
pub fn moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(1);
    let mut sum = 0.0;
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            sum += v;
            if i >= window {
                sum -= values[i - window];
            }
            sum / (i + 1).min(window) as f64
        })
        .collect()
}

/// Episode records as CSV: `episode,return,steps,outcome,explorations,restricted`.
pub fn episodes_csv(records: &[EpisodeRecord]) -> String {
    let mut csv = String::from("episode,return,steps,outcome,explorations,restricted\n");
    for r in records {
        csv += &format!(
            "{},{:.4},{},{},{},{}\n",
            r.episode,
            r.ret,
            r.steps,
            r.outcome.name(),
            r.explorations,
            r.restricted
        );
    }
    csv
}

/// What a training run did, from its episode records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingSummary {
    pub episodes: u32,
    pub steps: u64,
    pub finals: u32,
    pub failures: u32,
    pub truncations: u32,
    pub explorations: u64,
    pub restricted_explorations: u64,
    pub mean_return: f64,
    /// Mean return over the last 100 episodes (all, when fewer).
    pub mean_return_last_100: f64,
    /// The first episode that reached the final state.
    pub first_final_episode: Option<u32>,
}

impl TrainingSummary {
    pub fn of(records: &[EpisodeRecord]) -> TrainingSummary {
        let count = |o: Outcome| records.iter().filter(|r| r.outcome == o).count() as u32;
        let returns: Vec<f64> = records.iter().map(|r| r.ret).collect();
        let tail = &returns[returns.len().saturating_sub(100)..];
        TrainingSummary {
            episodes: records.len() as u32,
            steps: records.iter().map(|r| r.steps as u64).sum(),
            finals: count(Outcome::Final),
            failures: count(Outcome::Failed),
            truncations: count(Outcome::Truncated),
            explorations: records.iter().map(|r| r.explorations as u64).sum(),
            restricted_explorations: records.iter().map(|r| r.restricted as u64).sum(),
            mean_return: MeanStd::of(&returns).mean,
            mean_return_last_100: MeanStd::of(tail).mean,
            first_final_episode: records
                .iter()
                .find(|r| r.outcome == Outcome::Final)
                .map(|r| r.episode),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_std_and_moving_average() {
        let m = MeanStd::of(&[1.0, -1.0, 1.0, -1.0]);
        assert_eq!((m.mean, m.std, m.n), (0.0, 1.0, 4));
        assert_eq!(
            moving_average(&[1.0, 2.0, 3.0, 4.0], 2),
            vec![1.0, 1.5, 2.5, 3.5]
        );
    }
}
