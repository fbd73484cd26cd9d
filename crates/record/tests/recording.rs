//! Recordings read back with rerun's own decoder: the entities are there, frames follow the
//! simulated time and the rate, cell colours follow the discretized dirt, a break shows at its
//! step, and recording changes nothing in the simulation.

use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;
use std::path::Path;

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use tabletop_camera::{Images, Renderer};
use tabletop_grid::{Action, Env, Grid, Scene};
use tabletop_physics::{Object, Pose};
use tabletop_record::{CLEAN_COLOR, DIRTY_COLOR, GridStepLog, Recorder};
use tabletop_robot::{PhysicsEnv, WorldBuilder};

const RATE: f64 = 30.0;

fn chunks(path: &Path) -> Vec<Chunk> {
    let file = std::fs::File::open(path).unwrap();
    DecoderApp::decode_eager(BufReader::new(file))
        .unwrap()
        .filter_map(|msg| match msg.unwrap() {
            LogMsg::ArrowMsg(_, arrow) => Some(Chunk::from_arrow_msg(&arrow).unwrap()),
            _ => None,
        })
        .collect()
}

/// Plays `plan` in physics on the 3x1 paper scene, recording to `path` when given; returns the
/// objects' final poses, the recorder's frame count and the simulated time recorded.
fn play(plan: &[Action], path: Option<&Path>) -> (Vec<Pose>, u64, f64) {
    play_with(plan, path, false)
}

/// [`play`], the scene's cameras recorded too when `cameras`.
fn play_with(plan: &[Action], path: Option<&Path>, cameras: bool) -> (Vec<Pose>, u64, f64) {
    let scene = Scene::paper(3, 1).unwrap();
    let builder = WorldBuilder::builtin(scene.grid);
    let mut env = PhysicsEnv::new(builder.clone(), scene, 100).unwrap();
    let recorder = path.map(|p| {
        let recorder = Recorder::save(p, RATE).unwrap();
        if !cameras {
            return recorder;
        }
        let (world, _) = builder.build(&scene.initial_state(0)).unwrap();
        let renderer = Renderer::new(&world, &builder.model).unwrap();
        recorder.with_cameras(renderer, Images::ALL).unwrap()
    });
    if let Some(r) = &recorder {
        let hooks = r.clone();
        env.set_hooks(Some(Box::new(move || hooks.frame_hook())));
    }
    env.reset(0);
    let t0 = env.world().unwrap().time();
    if let Some(r) = &recorder {
        r.log_scene(env.world().unwrap(), &env.builder().model)
            .unwrap();
        r.start_episode(0, env.world().unwrap()).unwrap();
    }
    let mut ret = 0.0;
    for (k, &action) in plan.iter().enumerate() {
        let global = k as u64 + 1;
        if let Some(r) = &recorder {
            r.begin_step(global);
        }
        let step = env.step(action);
        ret += step.reward as f64;
        if let Some(r) = &recorder {
            let log = GridStepLog {
                episode: 0,
                step: k as u32,
                action: action.name(),
                reward: step.reward,
                ret,
                q_values: vec![],
                afforded: vec![],
                outcome: step.info.effect.name(),
            };
            r.log_grid_step(global, &log).unwrap();
        }
        if step.terminated {
            break;
        }
    }
    let world = env.world().unwrap();
    let poses = Object::ALL.iter().map(|&o| world.object_pose(o)).collect();
    let frames = recorder.as_ref().map_or(0, |r| {
        r.flush();
        r.frames()
    });
    (poses, frames, world.time() - t0)
}

fn by_entity(chunks: &[Chunk]) -> BTreeMap<String, Vec<&Chunk>> {
    let mut map: BTreeMap<String, Vec<&Chunk>> = BTreeMap::new();
    for c in chunks {
        map.entry(c.entity_path().to_string()).or_default().push(c);
    }
    map
}

#[test]
fn a_recording_holds_the_scene_frames_at_the_rate_and_the_dirt() {
    let dir = tempfile_dir();
    let path = dir.join("episode.rrd");
    // Pick up the sponge, clean cell 0, move right.
    let (_, frames, seconds) = play(
        &[Action::PickUp, Action::Clean, Action::GoRight],
        Some(&path),
    );
    let chunks = chunks(&path);
    let entities = by_entity(&chunks);
    let names: BTreeSet<&str> = entities.keys().map(String::as_str).collect();
    for expected in [
        "/world",
        "/world/table",
        "/world/cells",
        "/world/cup",
        "/world/sponge",
        "/world/cup/shape",
        "/world/sponge/shape",
        "/world/arm/base_link",
        "/world/arm/wrist_3_link",
        "/world/tool_target",
        "/robot/suction",
        "/dirt/wiped",
        "/grid/log",
        "/grid/return",
        "/grid/outcome",
    ] {
        assert!(
            names.contains(expected),
            "{expected} missing from {names:?}"
        );
    }
    // One frame per 1/30 s of simulated time, the first at the start.
    let expected = 1.0 + seconds * RATE;
    assert!(
        (frames as f64 - expected).abs() <= 1.5,
        "{frames} frames for {seconds} s"
    );
    let cup_rows: usize = entities["/world/cup"].iter().map(|c| c.num_rows()).sum();
    assert_eq!(cup_rows as u64, frames);
    // The last frame's cells: cell 0 wiped clean, the others still dirty.
    let colors = rerun::Boxes3D::descriptor_colors().component;
    let mut rows: Vec<(i64, Vec<rerun::components::Color>)> = entities["/world/cells"]
        .iter()
        .flat_map(|c| {
            let times = c.timelines()[&"sim_time".into()].times_raw().to_vec();
            let values: Vec<Vec<rerun::components::Color>> = c
                .iter_component::<rerun::components::Color>(colors)
                .map(|v| v.to_vec())
                .collect();
            times.into_iter().zip(values)
        })
        .collect();
    rows.sort_by_key(|(t, _)| *t);
    let last = &rows.last().unwrap().1;
    let rgb = |c: &rerun::components::Color| {
        let [r, g, b, _] = c.to_array();
        [r, g, b]
    };
    assert_eq!(rgb(&last[0]), CLEAN_COLOR);
    assert_eq!(rgb(&last[1]), DIRTY_COLOR);
    assert_eq!(rgb(&last[2]), DIRTY_COLOR);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_broken_cup_shows_at_the_step_it_broke() {
    let dir = tempfile_dir();
    let path = dir.join("broken.rrd");
    // Move over the cup with nothing held, then wipe: the wipe knocks it over at step 2.
    play(
        &[Action::GoRight, Action::Clean, Action::GoLeft],
        Some(&path),
    );
    let chunks = chunks(&path);
    let entities = by_entity(&chunks);
    let events = &entities["/events"];
    let steps: Vec<i64> = events
        .iter()
        .flat_map(|c| {
            c.timelines()
                .get(&"step".into())
                .map(|t| t.times_raw().to_vec())
                .unwrap_or_default()
        })
        .collect();
    assert_eq!(steps, [2]);
    assert!(entities.contains_key("/world/events/broken"));
    // The episode ended there: no step 3 was logged.
    let logged: Vec<i64> = entities["/grid/log"]
        .iter()
        .flat_map(|c| {
            c.timelines()
                .get(&"step".into())
                .unwrap()
                .times_raw()
                .to_vec()
        })
        .collect();
    assert_eq!(logged, [1, 2]);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn recording_changes_nothing_in_the_simulation() {
    let dir = tempfile_dir();
    let plan = [
        Action::PickUp,
        Action::Clean,
        Action::GoRight,
        Action::PutDown,
        Action::GoLeft,
    ];
    let (with, _, t1) = play(&plan, Some(&dir.join("a.rrd")));
    let (without, _, t2) = play(&plan, None);
    assert_eq!(format!("{with:?}"), format!("{without:?}"));
    assert_eq!(t1, t2);
    std::fs::remove_dir_all(dir).unwrap();
}

/// Each camera's pose follows every frame (its frustum in the 3D view) and its three images
/// come at the episode's start and at each grid step; the simulation is the same as without.
#[test]
fn a_recording_with_cameras_holds_their_poses_and_images_at_each_step() {
    let dir = tempfile_dir();
    let path = dir.join("cameras.rrd");
    let plan = [Action::PickUp, Action::Clean, Action::GoRight];
    let (with, frames, _) = play_with(&plan, Some(&path), true);
    let (without, _, _) = play(&plan, None);
    assert_eq!(format!("{with:?}"), format!("{without:?}"));
    let chunks = chunks(&path);
    let entities = by_entity(&chunks);
    let rows = |entity: &str| -> usize {
        entities
            .get(entity)
            .unwrap_or_else(|| panic!("{entity} missing"))
            .iter()
            .map(|c| c.num_rows())
            .sum()
    };
    for camera in ["front", "wrist"] {
        let path = format!("/world/cameras/{camera}");
        // The pinhole (static) and one pose per frame.
        assert_eq!(rows(&path) as u64, frames + 1, "{path}");
        // The images at the start and at each step; the segmentation's names and colours
        // (its annotation context, static) beside them.
        for (image, extra) in [("rgb", 0), ("depth", 0), ("segmentation", 1)] {
            let expected = plan.len() + 1 + extra;
            assert_eq!(rows(&format!("{path}/{image}")), expected, "{path}/{image}");
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

fn tempfile_dir() -> std::path::PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNT: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "tabletop-record-{}-{}",
        std::process::id(),
        COUNT.fetch_add(1, Ordering::SeqCst)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[allow(dead_code)]
fn unused(_: Grid) {}

#[test]
fn a_recording_opens_on_the_arm_first_and_large() {
    let dir = tempfile_dir();
    let path = dir.join("layout.rrd");
    play(&[Action::GoRight], Some(&path));
    let file = std::fs::File::open(&path).unwrap();
    let messages: Vec<LogMsg> = DecoderApp::decode_eager(BufReader::new(file))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    // The file carries a default blueprint: the viewer lays the recording out with it.
    let stores: Vec<rerun::StoreKind> = messages
        .iter()
        .filter_map(|m| match m {
            LogMsg::SetStoreInfo(info) => Some(info.info.store_id.kind()),
            _ => None,
        })
        .collect();
    assert!(stores.contains(&rerun::StoreKind::Blueprint), "{stores:?}");
    let blueprint: Vec<String> = messages
        .iter()
        .filter_map(|m| match m {
            LogMsg::ArrowMsg(store, arrow) if store.kind() == rerun::StoreKind::Blueprint => {
                Some(format!("{}", Chunk::from_arrow_msg(arrow).unwrap()))
            }
            _ => None,
        })
        .collect();
    let text = blueprint.join("\n");
    for needle in ["3D", "TimeSeries", "TextLog", "/world"] {
        assert!(text.contains(needle), "no {needle} in the blueprint");
    }
}

/// `finish` ends a recording file (rerun's end-of-stream footer) while the recorder is still
/// alive, and returns the first failed write: a full disk (`/dev/full`) is an error, not a torn
/// recording passed off as whole (rerun's own file sink only logged it). `read_recording`
/// refuses a file cut short anywhere.
#[test]
fn finish_ends_the_file_and_reports_a_failed_write() {
    let dir = tempfile_dir();
    let path = dir.join("curves.rrd");
    let log = |recorder: &Recorder| {
        for episode in 0..200 {
            recorder
                .log_training_episode(episode, -1.0, -0.5, episode, 0.1)
                .unwrap();
        }
    };
    let recorder = Recorder::save_curves(&path).unwrap();
    log(&recorder);
    recorder.finish().unwrap();
    let messages = tabletop_record::read_recording(&path).unwrap();
    assert!(messages > 2, "{messages} messages");
    let bytes = std::fs::read(&path).unwrap();
    for cut in [8, bytes.len() / 2, bytes.len() - 1] {
        let torn = dir.join(format!("cut{cut}.rrd"));
        std::fs::write(&torn, &bytes[..cut]).unwrap();
        assert!(
            tabletop_record::read_recording(&torn).is_err(),
            "cut at {cut} of {}",
            bytes.len()
        );
    }
    drop(recorder);
    assert_eq!(std::fs::read(&path).unwrap(), bytes, "written after finish");
    let full = Path::new("/dev/full");
    if full.exists() {
        let recorder = Recorder::save_curves(full).unwrap();
        log(&recorder);
        let err = recorder.finish().unwrap_err().to_string();
        assert!(err.contains("No space left on device"), "{err}");
    } else {
        eprintln!("no /dev/full here: the failed write is not tried");
    }
    std::fs::remove_dir_all(dir).unwrap();
}
