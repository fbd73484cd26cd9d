//! `SweepCore`: a sweep from Python, for launchers that spread its runs over a cluster's
//! workers: prepare (the learned models trained or read), run a list of runs and hand back
//! their digests as JSON, and write the report from every run's digest.

use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use tabletop_learn::SarsaConfig;
use tabletop_report::RunDigest;
use tabletop_runs::sweep::{ModelsDir, Sweep, SweepOptions, read_run, write_report, write_run};

use crate::errors::to_py;

#[pyclass(module = "tabletop._core")]
pub struct SweepCore {
    sweep: Sweep,
}

#[pymethods]
impl SweepCore {
    /// The sweep `tabletop reproduce` runs with the same options; models trained into (or read
    /// from) `models`, only read when `shipped`.
    #[new]
    #[pyo3(signature = (models, *, shipped=false, sizes=None, seeds=10, episodes=1000, max_steps=100, accuracy=0.9, eval_episodes=10, window=20, backend="grid", alpha=0.3, gamma=0.9, epsilon=0.1, learned=None, learned_sizes=None, transformer_sizes=None, model_steps=None, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        models: PathBuf,
        shipped: bool,
        sizes: Option<Vec<String>>,
        seeds: u32,
        episodes: u32,
        max_steps: u32,
        accuracy: f64,
        eval_episodes: u32,
        window: usize,
        backend: &str,
        alpha: f64,
        gamma: f64,
        epsilon: f64,
        learned: Option<Vec<String>>,
        learned_sizes: Option<Vec<String>>,
        transformer_sizes: Option<Vec<String>>,
        model_steps: Option<u64>,
        threads: Option<usize>,
    ) -> PyResult<SweepCore> {
        let sarsa = SarsaConfig {
            alpha,
            gamma,
            epsilon,
        };
        sarsa
            .validate()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        if seeds == 0 || episodes == 0 || max_steps == 0 || eval_episodes == 0 || window == 0 {
            return Err(PyValueError::new_err(
                "seeds, episodes, max_steps, eval_episodes and window must be at least 1",
            ));
        }
        let options = SweepOptions {
            sizes,
            seeds,
            episodes,
            max_steps,
            accuracy,
            eval_episodes,
            window,
            backend: backend.to_string(),
            sarsa,
            learned: learned.unwrap_or_else(|| vec!["mlp".into(), "transformer".into()]),
            learned_sizes,
            transformer_sizes: transformer_sizes
                .unwrap_or_else(|| vec!["3x1".into(), "2x2".into(), "3x2".into()]),
            model_steps,
            variation: None,
            camera_model: None,
            settle: None,
        };
        let models = ModelsDir {
            dir: models,
            shipped,
        };
        let pool = pool(threads)?;
        let sweep = py
            .detach(|| pool.install(|| Sweep::prepare(&options, &models, &|_, _| {})))
            .map_err(to_py)?;
        Ok(SweepCore { sweep })
    }

    /// How many runs the sweep has.
    #[getter]
    fn runs(&self) -> usize {
        self.sweep.runs()
    }

    /// The key a saved run of index `index` carries.
    fn key(&self, index: usize) -> PyResult<String> {
        self.check(index)?;
        Ok(self.sweep.key(index).to_string())
    }

    /// The runs of shard `shard` (from 1) of `shards`, balanced by expected cost.
    fn shard(&self, shard: usize, shards: usize) -> PyResult<Vec<usize>> {
        if shard == 0 || shard > shards {
            return Err(PyValueError::new_err(format!(
                "shard {shard} of {shards}: expected 1 ≤ shard ≤ shards"
            )));
        }
        Ok(self.sweep.shard(shard, shards))
    }

    /// Runs `indices` (the GIL released) and returns `[(index, digest JSON)]`.
    #[pyo3(signature = (indices, threads=None))]
    fn run(
        &self,
        py: Python<'_>,
        indices: Vec<usize>,
        threads: Option<usize>,
    ) -> PyResult<Vec<(usize, String)>> {
        for &i in &indices {
            self.check(i)?;
        }
        let pool = pool(threads)?;
        let digests = py.detach(|| pool.install(|| self.sweep.run(&indices, &|_, _| {})));
        digests
            .into_iter()
            .map(|(i, d)| {
                serde_json::to_string(&d)
                    .map(|json| (i, json))
                    .map_err(|e| PyValueError::new_err(e.to_string()))
            })
            .collect()
    }

    /// The digest JSON of run `index` saved in `out/runs`, if it is there for this sweep.
    fn saved_run(&self, out: PathBuf, index: usize) -> PyResult<Option<String>> {
        self.check(index)?;
        read_run(&out, index, self.sweep.key(index))
            .map(|d| serde_json::to_string(&d).map_err(|e| PyValueError::new_err(e.to_string())))
            .transpose()
    }

    /// Saves run `index`'s digest JSON as `out/runs/NNNNN.json`, as `tabletop reproduce` does.
    fn save_run(&self, out: PathBuf, index: usize, digest: &str) -> PyResult<()> {
        self.check(index)?;
        let digest: RunDigest = serde_json::from_str(digest)
            .map_err(|e| PyValueError::new_err(format!("digest of run {index}: {e}")))?;
        std::fs::create_dir_all(out.join("runs")).map_err(|e| {
            PyValueError::new_err(format!("cannot create {}: {e}", out.join("runs").display()))
        })?;
        write_run(&out, index, self.sweep.key(index), &digest).map_err(to_py)
    }

    /// Writes the report (figures, `report.md`, `report.json`) into `out` from every run's
    /// digest JSON, in run order; returns the Markdown.
    fn write_report(&self, py: Python<'_>, out: PathBuf, digests: Vec<String>) -> PyResult<String> {
        if digests.len() != self.sweep.runs() {
            return Err(PyValueError::new_err(format!(
                "{} digests for {} runs: expected one per run",
                digests.len(),
                self.sweep.runs()
            )));
        }
        let digests = digests
            .iter()
            .enumerate()
            .map(|(i, json)| {
                serde_json::from_str::<RunDigest>(json)
                    .map_err(|e| PyValueError::new_err(format!("digest of run {i}: {e}")))
            })
            .collect::<PyResult<Vec<_>>>()?;
        let report = self.sweep.report(digests);
        std::fs::create_dir_all(&out)
            .map_err(|e| PyValueError::new_err(format!("cannot create {}: {e}", out.display())))?;
        py.detach(|| write_report(&out, &report)).map_err(to_py)
    }
}

impl SweepCore {
    fn check(&self, index: usize) -> PyResult<()> {
        if index >= self.sweep.runs() {
            return Err(PyValueError::new_err(format!(
                "run {index} is out of range: the sweep has {} runs",
                self.sweep.runs()
            )));
        }
        Ok(())
    }
}

fn pool(threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n);
    }
    builder
        .build()
        .map_err(|e| PyValueError::new_err(format!("cannot start the worker threads: {e}")))
}
