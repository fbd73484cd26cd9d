//! The cameras from the command line: `render` writes frames, `bench camera` measures them,
//! `record --cameras` and `train --rerun --cameras` log them, and bad cameras are refused.

mod common;

use std::path::Path;

use common::{ok, path, refused, temp};

fn index(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("frames.json")).unwrap()).unwrap()
}

/// The size and bit depth of a PNG, read from its header.
fn png_header(file: &Path) -> (u32, u32, u8, u8) {
    let bytes = std::fs::read(file).unwrap();
    assert_eq!(&bytes[1..4], b"PNG", "{}", file.display());
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (be(16), be(20), bytes[24], bytes[25])
}

#[test]
fn render_writes_each_camera_s_images_and_an_index() {
    let dir = temp();
    let out = dir.path().join("start");
    let text = ok(&[
        "render",
        "--scene",
        "scenes/3x1.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(text.contains("rendered 1 frames of 2 camera(s)"), "{text}");
    let json = index(&out);
    let names: Vec<_> = json["cameras"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["front", "wrist"]);
    assert_eq!(json["segments"][0], "background");
    assert_eq!(json["segments"][2], "cup");
    for camera in ["front", "wrist"] {
        // 8-bit colour (type 2), 16-bit grey (type 0) for depth in millimetres and for ids.
        assert_eq!(
            png_header(&out.join(format!("0000-{camera}-rgb.png"))),
            (128, 128, 8, 2)
        );
        assert_eq!(
            png_header(&out.join(format!("0000-{camera}-depth.png"))),
            (128, 128, 16, 0)
        );
        assert_eq!(
            png_header(&out.join(format!("0000-{camera}-segmentation.png"))),
            (128, 128, 16, 0)
        );
    }
    // The same scene, seed and step: the same bytes.
    let again = dir.path().join("again");
    ok(&[
        "render",
        "--scene",
        "scenes/3x1.toml",
        "--threads",
        "2",
        "--out",
        again.to_str().unwrap(),
    ]);
    for file in [
        "0000-front-rgb.png",
        "0000-wrist-depth.png",
        "0000-front-segmentation.png",
    ] {
        assert_eq!(
            std::fs::read(out.join(file)).unwrap(),
            std::fs::read(again.join(file)).unwrap(),
            "{file}"
        );
    }
}

#[test]
fn render_plays_a_policy_a_frame_per_step() {
    let dir = temp();
    let run = path(dir.path(), "run");
    ok(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--affordances",
        "oracle",
        "--best",
        "--episodes",
        "300",
        "--seed",
        "7",
        "--out",
        &run,
    ]);
    let q = Path::new(&run).join("q.bin").display().to_string();
    let out = dir.path().join("frames");
    ok(&[
        "render",
        "--scene",
        "scenes/3x1.toml",
        "--policy",
        &q,
        "--camera",
        "front",
        "--images",
        "rgb",
        "--out",
        out.to_str().unwrap(),
    ]);
    let json = index(&out);
    let frames = json["frames"].as_array().unwrap();
    assert_eq!(frames[0]["action"], serde_json::Value::Null);
    assert_eq!(frames[1]["action"], "pick_up");
    assert!(frames.len() > 10, "{} frames", frames.len());
    let files: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(
        files
            .iter()
            .filter(|f| f.ends_with("-front-rgb.png"))
            .count(),
        frames.len()
    );
    assert!(
        !files
            .iter()
            .any(|f| f.contains("wrist") || f.contains("depth")),
        "{files:?}"
    );
    // The frames differ as the arm works.
    assert_ne!(
        std::fs::read(out.join("0000-front-rgb.png")).unwrap(),
        std::fs::read(out.join("0001-front-rgb.png")).unwrap()
    );
}

#[test]
fn bad_cameras_are_refused_naming_the_field_and_nothing_is_written() {
    let dir = temp();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    refused(
        &[
            "render",
            "--scene",
            "scenes/3x1.toml",
            "--camera",
            "top",
            "--out",
            o,
        ],
        "camera `top` is unknown: the scene's cameras are front, wrist",
    );
    refused(
        &[
            "render",
            "--scene",
            "scenes/3x1.toml",
            "--images",
            "rgb,normals",
            "--out",
            o,
        ],
        "image `normals` is unknown: expected rgb, depth, segmentation",
    );
    let scene = dir.path().join("scene.toml");
    for (fields, needle) in [
        (
            "width = 0",
            "physics.camera[0] (`top`).width = 0: expected pixels in [1, 2048]",
        ),
        (
            "height = 100000",
            "physics.camera[0] (`top`).height = 100000",
        ),
        (
            "fov_degrees = 180",
            "fov_degrees = 180: expected degrees in (0, 180)",
        ),
        (
            "near = 2.0\nfar = 1.0",
            "far = 1: expected metres above near (2)",
        ),
        (
            "link = \"elbow\"",
            "has no link `elbow` (physics.camera[0].link): its links are",
        ),
        (
            "up = [0, 0, 1]",
            "physics.camera[0] (`top`).up = [0.0, 0.0, 1.0]: expected a direction not along the line of sight",
        ),
    ] {
        // A camera straight above the table, its image's up along world x unless `fields` says.
        let up = if fields.starts_with("up") {
            ""
        } else {
            "up = [1, 0, 0]\n"
        };
        std::fs::write(
            &scene,
            format!("[table]\nwidth = 3\nheight = 1\n[[physics.camera]]\nname = \"top\"\neye = [0.45, 0, 1]\ntarget = [0.45, 0, 0]\n{up}{fields}\n"),
        )
        .unwrap();
        refused(
            &["render", "--scene", scene.to_str().unwrap(), "--out", o],
            needle,
        );
    }
    assert!(!out.exists(), "nothing written");
}

#[test]
fn bench_camera_reports_frames_per_second_per_image_size_and_threads() {
    let json: serde_json::Value =
        serde_json::from_str(&ok(&["bench", "camera", "--json", "--seconds", "0.01"])).unwrap();
    let cases = json["cases"].as_array().unwrap();
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(2);
    // Two scenes (the shipped arm's, the Panda's) × three sizes × three images × threads.
    assert_eq!(cases.len(), 2 * 3 * 3 * threads);
    for side in [84, 128, 256] {
        for image in ["rgb", "depth", "segmentation"] {
            assert!(
                cases
                    .iter()
                    .any(|c| c["width"] == side && c["image"] == image)
            );
        }
    }
    assert!(
        cases
            .iter()
            .all(|c| c["frames_per_second"].as_f64().unwrap() > 0.0)
    );
    assert_eq!(json["cameras"][0]["name"], "front");
}

#[test]
fn record_and_train_log_the_cameras_when_asked() {
    let dir = temp();
    let run = path(dir.path(), "run");
    let rrd = path(dir.path(), "train.rrd");
    ok(&[
        "train",
        "--backend",
        "physics",
        "--scene",
        "scenes/3x1.toml",
        "--affordances",
        "oracle",
        "--best",
        "--episodes",
        "2",
        "--max-steps",
        "6",
        "--out",
        &run,
        "--rerun",
        &rrd,
        "--cameras",
    ]);
    let with_cameras = std::fs::metadata(&rrd).unwrap().len();
    assert!(tabletop_record::read_recording(Path::new(&rrd)).unwrap() > 10);
    let q = Path::new(&run).join("q.bin").display().to_string();
    let plain = path(dir.path(), "plain.rrd");
    let seen = path(dir.path(), "seen.rrd");
    let record = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "record",
            "--scene",
            "scenes/3x1.toml",
            "--policy",
            &q,
            "--episodes",
            "1",
            "--max-steps",
            "4",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        ok(&args)
    };
    record(&plain, &[]);
    record(&seen, &["--cameras"]);
    let (plain, seen) = (
        std::fs::metadata(&plain).unwrap().len(),
        std::fs::metadata(&seen).unwrap().len(),
    );
    // Two cameras' three images at five moments (the start and four steps), compressed in the
    // file to some kilobytes each, are most of it.
    assert!(seen > plain + 2 * 3 * 5 * 5_000, "{seen} vs {plain}");
    assert!(with_cameras > 2 * 3 * 5 * 5_000, "{with_cameras}");
    refused(
        &[
            "train",
            "--scene",
            "scenes/3x1.toml",
            "--out",
            &path(dir.path(), "grid"),
            "--rerun",
            &path(dir.path(), "g.rrd"),
            "--cameras",
        ],
        "--cameras records the arm: it needs --backend physics",
    );
}
