//! The reproduction's report as Markdown and figures: Table III, the evaluation and training
//! tables, the learned models, and why each method does what it does.

use crate::markdown::Table;
use crate::plot::{Curve, Figure, Stroke};
use crate::reproduce::{MethodReport, OPTIMUM_BUDGET, PaperReport, SOLVED_RETURN, SizeReport};
use tabletop_grid::route_return;
use tabletop_learn::{AffordanceSpec, Method, Mode};

impl PaperReport {
    /// The report as Markdown; figures are linked as `figure_<size>.png`.
    pub fn to_markdown(&self) -> String {
        let c = &self.config;
        let labels: Vec<String> = c.methods().iter().map(Method::label).collect();
        let mut md = String::new();
        md +=
            "# Reproduction: Contextual Affordances for Safe Exploration in Robotic Scenarios\n\n";
        md += &format!(
            "SARSA with α = {}, γ = {}, ε = {}; {} episodes × at most {} steps per run; {} seeds per \
             table size and method; affordances from an oracle of accuracy {} (fixed noise). \
             Evaluation: the greedy policy (ε = 0), {} episodes per seed; the shielded method \
             keeps its shield when evaluated. Backend: {}.\n\n",
            c.sarsa.alpha,
            c.sarsa.gamma,
            c.sarsa.epsilon,
            c.episodes,
            c.max_steps,
            c.seeds,
            c.accuracy,
            c.eval_episodes,
            if c.backend == "physics" {
                "physics (rapier, the arm's motion primitives)"
            } else {
                "grid (the rules)"
            }
        );
        if let Some(v) = &c.variation {
            let agreement: Vec<String> = v
                .agreement
                .iter()
                .map(|(size, agree, trials)| {
                    format!(
                        "{size} {agree}/{trials} ({:.1} %)",
                        100.0 * *agree as f64 / (*trials).max(1) as f64
                    )
                })
                .collect();
            md += &format!(
                "The physical world varies from episode to episode: {}. The rules are then not \
                 ground truth (every outcome is the physics'); physics agreed with them on {} of \
                 the trials of every action from sampled states.\n\n",
                v.described,
                agreement.join(", ")
            );
        }
        if let Some(camera) = &c.camera {
            md += &format!(
                "Camera affordances: the column of the best method on the camera model `{}` \
                 (a convolutional network on the frames of {}, trained on physical datasets of \
                 {}) renders its cameras at every step and asks it which actions fail; one model \
                 serves every size.\n\n",
                camera.path,
                camera.cameras.join(" and "),
                camera.trained_on.join(", ")
            );
        }
        md += "## Table III: state space\n\n";
        let mut t = Table::new([
            "Dimensions",
            "Total states",
            "Total (state, action) pairs",
            "Optimum from the start (steps, return)",
        ]);
        for row in &self.table_iii {
            t.row([
                row.size.clone(),
                thousands(row.states),
                thousands(row.pairs),
                match row.optimum {
                    Some(steps) if steps <= c.max_steps => {
                        format!("{steps}, {:.2}", route_return(steps))
                    }
                    Some(steps) => format!(
                        "{steps}, {:.2}: longer than an episode's {} steps",
                        route_return(steps),
                        c.max_steps
                    ),
                    None => format!(
                        "not searched (over {} states)",
                        thousands(OPTIMUM_BUDGET as u64)
                    ),
                },
            ]);
        }
        md += &t.render();

        md += "\n## Evaluation: greedy return, mean ± std over seeds × episodes\n\n";
        let mut header = vec!["Dimensions".to_string()];
        header.extend(labels.iter().cloned());
        header.extend(["paper: classic".into(), "paper: affordances".into()]);
        let mut t = Table::new(header);
        for size in &self.sizes {
            let mut row = vec![size.size.clone()];
            row.extend(
                size.methods
                    .iter()
                    .map(|m| cell_of(m, &|m| m.evaluation.to_string())),
            );
            match size.paper_evaluation {
                Some((classic, aff)) => {
                    row.push(format!("{:.2} ± {:.2}", classic.0, classic.1));
                    row.push(format!("{:.2} ± {:.2}", aff.0, aff.1));
                }
                None => row.extend(["–".to_string(), "–".to_string()]),
            }
            t.row(row);
        }
        md += &t.render();

        md += &self.explanations();

        let mut section = |title: &str, cell: &dyn Fn(&MethodReport) -> String| {
            md += &format!("\n## {title}\n\n");
            let mut header = vec!["Dimensions".to_string()];
            header.extend(labels.iter().cloned());
            let mut t = Table::new(header);
            for size in &self.sizes {
                let mut row = vec![size.size.clone()];
                row.extend(size.methods.iter().map(|m| cell_of(m, cell)));
                t.row(row);
            }
            md += &t.render();
        };
        section(
            &format!("Evaluation: seeds solved (greedy return ≥ {SOLVED_RETURN})"),
            &|m| format!("{} of {}", m.seeds_solved, c.seeds),
        );
        section("Evaluation: success rate of the greedy policy", &|m| {
            format!("{:.0}%", 100.0 * m.evaluation_success_rate)
        });
        section(
            "Training: failed episodes per run, mean ± std over seeds",
            &|m| {
                format!(
                    "{:.1} ± {:.1}",
                    m.training_failures.mean, m.training_failures.std
                )
            },
        );
        section(
            "Training: episodes that reached the final state per run",
            &|m| {
                format!(
                    "{:.1} ± {:.1}",
                    m.training_finals.mean, m.training_finals.std
                )
            },
        );
        section("Training: mean return of the last 100 episodes", &|m| {
            m.last_100_return.to_string()
        });
        section(
            "Training: reward collected over the whole run (the area under the training curve)",
            &|m| {
                format!(
                    "{:.0} ± {:.0}",
                    m.collected_reward.mean, m.collected_reward.std
                )
            },
        );
        section(
            "Training: exploratory draws restricted by affordances per run",
            &|m| format!("{:.0}", m.restricted_explorations.mean),
        );

        if !c.learned.is_empty() {
            md += &self.learned_markdown();
        }

        md += &format!(
            "\n## Figure 2: average collected reward during training\n\nMoving average over {} \
             episodes, mean over seeds; the band is ± one standard deviation across seeds.\n\n",
            c.window
        );
        for size in &self.sizes {
            for (suffix, figure) in self.figures(size) {
                md += &format!("![{}](figure_{}{suffix}.png)\n\n", figure.title, size.size);
            }
        }
        md
    }

    /// The Figure-2-style plots of one table size, with the file-name suffix of each: the
    /// paper's two methods beside the project's best (`""`), then the learned affordance
    /// sources (`"_learned"`) where there are any. Each method keeps one colour and dash in both.
    pub fn figures(&self, size: &SizeReport) -> Vec<(&'static str, Figure)> {
        let methods = self.config.methods();
        let is_learned = |m: &Method| matches!(m.affordances, AffordanceSpec::Model { .. });
        let paper_and_best = |m: &Method| {
            let paper = m.techniques.is_paper() && m.mode == Mode::Explore && !is_learned(m);
            paper || (!m.techniques.is_paper() && !is_learned(m))
        };
        let mut figures = vec![("", self.figure(size, "", &|i| paper_and_best(&methods[i])))];
        let learned = self.figure(size, ", learned affordances", &|i| is_learned(&methods[i]));
        if !learned.curves.is_empty() {
            figures.push(("_learned", learned));
        }
        figures
    }

    /// The methods of `size` that `keep` picks by column.
    fn figure(&self, size: &SizeReport, what: &str, keep: &dyn Fn(usize) -> bool) -> Figure {
        let strokes = [Stroke::Solid, Stroke::Dashed, Stroke::Dotted];
        let curves = size
            .methods
            .iter()
            .enumerate()
            .filter(|&(i, _)| keep(i))
            .filter_map(|(i, m)| Some((i, m.as_ref()?)))
            .map(|(i, m)| {
                let lower = m
                    .curve_mean
                    .iter()
                    .zip(&m.curve_std)
                    .map(|(a, s)| a - s)
                    .collect();
                let upper = m
                    .curve_mean
                    .iter()
                    .zip(&m.curve_std)
                    .map(|(a, s)| a + s)
                    .collect();
                Curve {
                    band: Some((lower, upper)),
                    ..Curve::line(m.method.clone(), i, strokes[i % 3], m.curve_mean.clone())
                }
            })
            .collect();
        Figure {
            title: format!(
                "{} table{what}: average collected reward during training",
                size.size
            ),
            x_label: "episode".into(),
            y_label: format!("return (moving average, {} episodes)", self.config.window),
            curves,
            y_range: Some((-1.6, 1.1)),
            x_values: None,
        }
    }
}

/// A table cell: the method's figure, or a dash where it was not run.
fn cell_of(m: &Option<MethodReport>, cell: &dyn Fn(&MethodReport) -> String) -> String {
    m.as_ref().map_or_else(|| "–".to_string(), cell)
}

impl PaperReport {
    /// The learned-affordances section: each model's quality, then training failures and
    /// final return beside no affordances and the oracle.
    fn learned_markdown(&self) -> String {
        let c = &self.config;
        let mut md = String::from("\n## Learned affordances\n\n");
        md += "Each model is trained on the dataset of a classic SARSA run of its table (seed \
               1000, not one of the evaluated seeds), on the states of a split by state; \
               held-out figures are on the other states' (state, action) pairs, \"all states\" \
               on every pair of every reachable state against the rules. \"Unsafe\" is the \
               positive class.\n\n";
        let mut rows = Vec::new();
        for learned in &c.learned {
            for ((size, _), model) in c.scenes.iter().zip(&learned.models) {
                let Some(m) = model else { continue };
                let figures = ModelFigures {
                    parameters: m.parameters as u64,
                    file_bytes: m.file_bytes,
                    dataset_rows: m.dataset_rows as u64,
                    held_out: m.held_out,
                    all_states: m.all_states,
                };
                rows.push((size.clone(), learned.kind.clone(), figures));
            }
        }
        let t = models_table(rows);
        md += &t.render();
        md +=
            "\nTraining failures per run and greedy return (mean ± std), by affordance source:\n\n";
        let labels: Vec<String> = c.methods().iter().map(Method::label).collect();
        let mut header = vec!["Dimensions".to_string()];
        header.extend(labels);
        let mut t = Table::new(header);
        for (index, size) in self.sizes.iter().enumerate() {
            if c.learned.iter().all(|l| l.models[index].is_none()) {
                continue;
            }
            let mut row = vec![size.size.clone()];
            row.extend(size.methods.iter().map(|m| {
                cell_of(m, &|m| {
                    format!(
                        "{:.0} failures, return {}",
                        m.training_failures.mean, m.evaluation
                    )
                })
            }));
            t.row(row);
        }
        md += &t.render();
        md
    }
}

/// `98304` → `98,304`.
pub fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, ch) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

impl PaperReport {
    /// Per size, a few sentences on why each method does what it does, from its figures.
    fn explanations(&self) -> String {
        let c = &self.config;
        let methods = c.methods();
        fn find<'a>(
            methods: &[Method],
            size: &'a SizeReport,
            pick: &dyn Fn(&Method) -> bool,
        ) -> Option<&'a MethodReport> {
            methods
                .iter()
                .zip(&size.methods)
                .find(|(m, _)| pick(m))
                .and_then(|(_, r)| r.as_ref())
        }
        let find = |size, pick: &dyn Fn(&Method) -> bool| find(&methods, size, pick);
        let oracle = |m: &Method| matches!(m.affordances, AffordanceSpec::Oracle { .. });
        let mut md = String::from("\n## Why each method does what it does\n\n");
        md += &format!(
            "With γ = {gamma} and −0.01 a step, a loop of safe no-op steps is worth −0.01/(1 − γ) = \
             {loop_value:.2} however long it lasts. A route to the final state is worth more \
             only once it is known: while random exploration fails on the way (−1 each time), \
             the values along it stay below the loop's, and classic SARSA settles into the \
             loop. Untried actions start at 0, above every tried safe action (negative) and \
             above a known route of more than {break_even} steps. The paper's methods explore \
             at random; the best method explores by its model of what it has seen.\n\n",
            gamma = c.sarsa.gamma,
            loop_value = -0.01 / (1.0 - c.sarsa.gamma),
            break_even = break_even_steps(c.sarsa.gamma),
        );
        md += "- **classic SARSA** explores at random among every action: a route risked at \
               random fails long before it is worth more than the loop, so it settles into the \
               idle loop unless the table is small enough to stumble on the goal.\n";
        md += "- **affordances (explore)**: the random draws keep to the oracle's afforded set, \
               but the greedy branch still takes untried actions (value 0) over tried safe ones \
               (negative values), unsafe ones included.\n";
        md += "- **affordances (shield)**: every choice keeps to the afforded set, which cuts \
               failures; but with fixed noise a wrongly forbidden action stays forbidden for the \
               whole run, and where it lies on the way to the goal it cuts the route.\n";
        md += "- **the best method** (guided + sweeping 50 + vote, adaptive): frontier \
               exploration reaches the goal, a search guided by a learned estimate of the steps \
               to the goal then shortens the route where a shorter one looks likely (off every \
               known route it draws among the actions that have failed least), planning on the \
               model makes the route's values exact, the neighbours' vote outvotes the oracle's \
               independent wrong labels (each label is the majority over the state and the \
               states one dirty cell away), and the adaptive shield lets experience overrule a \
               wrong label that is left.\n\n";
        let n = c.seeds;
        let mut table = Table::new([
            "size",
            "method",
            "seeds solved",
            "training failures",
            "first success (median episode)",
            "in a few words",
        ]);
        let paper =
            |mode: Mode| move |m: &Method| oracle(m) && m.mode == mode && m.techniques.is_paper();
        let (explore, shield) = (paper(Mode::Explore), paper(Mode::Shield));
        let classic = |m: &Method| m.affordances == AffordanceSpec::None;
        let best = |m: &Method| oracle(m) && !m.techniques.is_paper() && m.techniques.settle == 0.0;
        // Per method: its name, which of the config's methods it is, and in a few words why it
        // falls short and why it solves.
        type Row<'a> = (&'a str, &'a dyn Fn(&Method) -> bool, [&'a str; 2]);
        let rows: [Row; 4] = [
            (
                "classic",
                &classic,
                ["settles into the idle loop", "stumbles on the goal"],
            ),
            (
                "affordances (explore)",
                &explore,
                [
                    "the greedy branch takes unsafe untried actions",
                    "the afforded draws find the goal",
                ],
            ),
            (
                "affordances (shield)",
                &shield,
                ["a wrongly forbidden action cuts the route", "no route cut"],
            ),
            (
                "best",
                &best,
                [
                    "the goal not found on every seed",
                    "finds and shortens the route",
                ],
            ),
        ];
        for size in &self.sizes {
            for (name, pick, [short, solved]) in &rows {
                let Some(r) = find(size, *pick) else { continue };
                let first = r
                    .median_first_final_episode
                    .map_or("never".to_string(), |e| e.to_string());
                let words = if r.seeds_solved == n { solved } else { short };
                table.row([
                    size.size.clone(),
                    name.to_string(),
                    format!("{} of {n}", r.seeds_solved),
                    format!("{:.0}", r.training_failures.mean),
                    first,
                    words.to_string(),
                ]);
            }
        }
        md += &table.render();
        md
    }
}

/// The largest k for which a route to the final state k steps away is worth more than an
/// untried action's initial 0, with −0.01 a step and +1 at the end.
fn break_even_steps(gamma: f64) -> u32 {
    let loop_value = -0.01 / (1.0 - gamma);
    let route = |k: u32| gamma.powi(k as i32 - 1) * (1.0 - loop_value) + loop_value;
    (1..10_000)
        .take_while(|&k| route(k) > 0.0)
        .last()
        .unwrap_or(0)
}

/// What the learned models' table gives of each model.
pub(crate) struct ModelFigures {
    pub parameters: u64,
    pub file_bytes: u64,
    pub dataset_rows: u64,
    /// Accuracy, precision and recall of "unsafe" on the held-out states, then on every state.
    pub held_out: (f64, f64, f64),
    pub all_states: (f64, f64, f64),
}

/// The learned models' table, one row per (size, kind, figures): the report's and the guide's.
pub(crate) fn models_table(
    rows: impl IntoIterator<Item = (String, String, ModelFigures)>,
) -> Table {
    let mut t = Table::new([
        "Dimensions",
        "model",
        "parameters",
        "file",
        "dataset rows",
        "held-out accuracy",
        "precision",
        "recall",
        "all-states accuracy",
        "precision",
        "recall",
    ]);
    let pct = |v: f64| format!("{:.1}%", 100.0 * v);
    for (size, kind, m) in rows {
        t.row([
            size,
            kind,
            thousands(m.parameters),
            format!("{:.2} MB", m.file_bytes as f64 / 1e6),
            thousands(m.dataset_rows),
            pct(m.held_out.0),
            pct(m.held_out.1),
            pct(m.held_out.2),
            pct(m.all_states.0),
            pct(m.all_states.1),
            pct(m.all_states.2),
        ]);
    }
    t
}
