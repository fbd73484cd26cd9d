//! A stock arm description, unmodified, from a scene that names only its URDF, the link a
//! suction tool is mounted on (and where on it), and the grid: the project mounts the tool and
//! works out the ready pose and posture, and the physics agrees with the rules.

mod common;

use common::{ok, path, refused, temp};

fn agreement(output: &str) -> &str {
    output
        .split("agreement ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().nth(1))
        .unwrap_or_else(|| panic!("no agreement in {output}"))
}

#[test]
fn the_franka_panda_agrees_with_the_rules_on_every_3x1_state_and_a_2x2_sample() {
    let all = ok(&[
        "check",
        "--scene",
        "scenes/panda-3x1.toml",
        "--samples",
        "100000",
    ]);
    assert!(all.contains("288 states"), "{all}");
    assert_eq!(agreement(&all), "(100.0%)", "{all}");
    let sample = ok(&[
        "check",
        "--scene",
        "scenes/panda-2x2.toml",
        "--samples",
        "120",
    ]);
    assert_eq!(agreement(&sample), "(100.0%)", "{sample}");
}

#[test]
fn a_bad_tool_or_an_unreachable_table_is_one_clear_error() {
    let dir = temp();
    let urdf = std::fs::canonicalize("urdf/franka_panda/panda.urdf").unwrap();
    let scene = |name: &str, arm: &str| {
        let p = dir.path().join(name);
        std::fs::write(
            &p,
            format!(
                "[table]\nwidth = 3\nheight = 1\n[physics.arm]\nurdf = {:?}\n{arm}",
                urdf.display().to_string()
            ),
        )
        .unwrap();
        path(dir.path(), name)
    };
    let cases = [
        (
            scene(
                "link.toml",
                "[physics.arm.tool]\nflange = \"panda_wrist\"\n",
            ),
            "no link `panda_wrist` (physics.arm.tool.flange): its links are panda_link0",
        ),
        (
            scene(
                "offset.toml",
                "[physics.arm.tool]\nflange = \"panda_hand\"\noffset = [0.0, 0.0, 2.0]\n",
            ),
            "physics.arm.tool.offset[2] = 2: expected metres in [-0.5, 0.5]",
        ),
        (
            scene(
                "pad.toml",
                "[physics.arm.tool]\nflange = \"panda_hand\"\npad_radius = 0\n",
            ),
            "physics.arm.tool.pad_radius = 0: expected a number in (0, 0.1]",
        ),
        (
            scene(
                "both.toml",
                "tool_link = \"panda_hand\"\n[physics.arm.tool]\nflange = \"panda_hand\"\n",
            ),
            "leave physics.arm.tool_link and suction_link out",
        ),
        (
            scene(
                "far.toml",
                "[physics.arm.tool]\nflange = \"panda_hand\"\noffset = [0.0, 0.0, 0.16]\n[physics.table]\ngrid_center = [2.5, 0.0]\n",
            ),
            "no pose with the tool pointing down over the grid's centre (2.5, 0) reaches every cell",
        ),
    ];
    for (scene, needle) in cases {
        refused(&["check", "--scene", &scene], needle);
    }
}
