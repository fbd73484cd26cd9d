//! `tabletop.train`: a training run with the command line's options, written to its folder as
//! `tabletop train` writes it, and its results handed back.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tabletop_learn::{EpisodeRecord, Exploration, Mode, Observer, OracleNoise, SarsaConfig};
use tabletop_runs::config::{LearnOptions, MethodOptions, RunConfig};
use tabletop_runs::train::TrainingRun;

use crate::errors::to_py;
use crate::scenes::load_scene;

/// Lets Ctrl-C reach Python between episodes: the run then saves and stops.
struct Signals<'a> {
    stop: &'a AtomicBool,
    error: Option<PyErr>,
}

impl Observer for Signals<'_> {
    fn on_episode(&mut self, _record: &EpisodeRecord) {
        if let Err(e) = Python::attach(|py| py.check_signals()) {
            self.error = Some(e);
            self.stop.store(true, Ordering::SeqCst);
        }
    }
}

fn parse<T>(field: &str, value: &str, parse: fn(&str) -> Result<T, String>) -> PyResult<T> {
    parse(value).map_err(|e| PyValueError::new_err(format!("{field}: {e}")))
}

/// The records as dicts of the columns of `episodes.csv`.
fn records_list<'py>(
    py: Python<'py>,
    records: &[EpisodeRecord],
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    records
        .iter()
        .map(|r| {
            let d = PyDict::new(py);
            d.set_item("episode", r.episode)?;
            d.set_item("return", r.ret)?;
            d.set_item("steps", r.steps)?;
            d.set_item("outcome", r.outcome.name())?;
            d.set_item("explorations", r.explorations)?;
            d.set_item("restricted", r.restricted)?;
            Ok(d)
        })
        .collect()
}

/// Trains a run into `out` (or goes on with the unfinished one there, `resume`), and returns
/// `(records, summary_json, out)`.
#[pyfunction]
#[pyo3(signature = (scene, out, *, backend="grid", affordances="none", accuracy=0.9, oracle_noise="fixed", mode="explore", lambda_=0.0, planning=0, exploration="epsilon-greedy", vote=false, settle=0.0, caution=0.0, failures_by_objects=false, objects_model=false, online_every=None, best=false, alpha=0.3, gamma=0.9, epsilon=0.1, episodes=1000, max_steps=100, seed=0, q_budget_mib=None, eval_episodes=10, checkpoint_every=None, force=false, resume=false))]
#[allow(clippy::too_many_arguments)]
pub fn train<'py>(
    py: Python<'py>,
    scene: Option<&str>,
    out: PathBuf,
    backend: &str,
    affordances: &str,
    accuracy: f64,
    oracle_noise: &str,
    mode: &str,
    lambda_: f64,
    planning: i64,
    exploration: &str,
    vote: bool,
    settle: f64,
    caution: f64,
    failures_by_objects: bool,
    objects_model: bool,
    online_every: Option<u32>,
    best: bool,
    alpha: f64,
    gamma: f64,
    epsilon: f64,
    episodes: i64,
    max_steps: i64,
    seed: u64,
    q_budget_mib: Option<u64>,
    eval_episodes: u32,
    checkpoint_every: Option<u32>,
    force: bool,
    resume: bool,
) -> PyResult<(Vec<Bound<'py, PyDict>>, String, PathBuf)> {
    let run = if resume {
        TrainingRun::resume(&out).map_err(to_py)?
    } else {
        let scene = scene.ok_or_else(|| {
            PyValueError::new_err(
                "scene is missing: give a shipped table size such as \"3x1\" or a scene file",
            )
        })?;
        let loaded = load_scene(scene).map_err(to_py)?;
        let count = |field: &str, v: i64| {
            u32::try_from(v).map_err(|_| {
                PyValueError::new_err(format!(
                    "{field} = {v} is out of range: expected a whole number"
                ))
            })
        };
        let defaults = LearnOptions::default();
        let options = LearnOptions {
            scene: None,
            backend: backend.to_string(),
            method: MethodOptions {
                affordances: affordances.to_string(),
                accuracy,
                oracle_noise: parse("oracle_noise", oracle_noise, OracleNoise::parse)?,
                mode: parse("mode", mode, Mode::parse)?,
                lambda: lambda_,
                planning: count("planning", planning)?,
                exploration: parse("exploration", exploration, Exploration::parse)?,
                vote,
                settle,
                caution,
                failures_by_objects,
                objects_model,
                online_every: match online_every {
                    Some(0) => {
                        return Err(PyValueError::new_err(
                            "online_every = 0: expected a whole number of steps, at least 1",
                        ));
                    }
                    every => every.unwrap_or(0),
                },
                best,
            },
            sarsa: SarsaConfig {
                alpha,
                gamma,
                epsilon,
            },
            episodes: count("episodes", episodes)?,
            max_steps: count("max_steps", max_steps)?,
            seed,
            q_budget_mib: q_budget_mib.unwrap_or(defaults.q_budget_mib),
        };
        let name = |field: &str| {
            if field == "lambda" {
                "lambda_".to_string()
            } else {
                field.to_string()
            }
        };
        let (loaded, spec) = options
            .resolve_scene(loaded, eval_episodes, &name)
            .map_err(to_py)?;
        let config = RunConfig::new(backend, &loaded, &spec);
        TrainingRun::create(&out, config, loaded, force).map_err(to_py)?
    };
    let mut run = run.checkpoint_every(checkpoint_every);
    let stop = AtomicBool::new(false);
    let mut signals = Signals {
        stop: &stop,
        error: None,
    };
    let finished = py
        .detach(|| run.train(&mut signals, &stop))
        .map_err(to_py)?;
    if !finished {
        let why = signals.error.take();
        let message = format!(
            "interrupted after {} of {} episodes, saved in {}: go on with tabletop.train(out=..., resume=True)",
            run.records().len(),
            run.spec.episodes,
            out.display()
        );
        return Err(match why {
            Some(e) if e.is_instance_of::<PyKeyboardInterrupt>(py) => {
                PyKeyboardInterrupt::new_err(message)
            }
            Some(e) => e,
            None => PyKeyboardInterrupt::new_err(message),
        });
    }
    let (summary, records) = py.detach(|| run.finish()).map_err(to_py)?;
    let summary =
        serde_json::to_string(&summary).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((records_list(py, &records)?, summary, out))
}
