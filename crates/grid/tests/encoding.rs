//! The paper's state encoding: Table III and the round trip.

use proptest::prelude::*;
use tabletop_grid::{Grid, GridError, Object, State, StateCode};

/// The paper's Table III: (width, height, states, (state, action) pairs).
const TABLE_III: [(u32, u32, u64, u64); 7] = [
    (3, 1, 1_536, 7_680),
    (4, 1, 3_072, 15_360),
    (5, 1, 49_152, 245_760),
    (6, 1, 98_304, 491_520),
    (7, 1, 196_608, 983_040),
    (2, 2, 3_072, 21_504),
    (3, 2, 98_304, 688_128),
];

#[test]
fn state_counts_match_the_papers_table_iii() {
    for (w, h, states, pairs) in TABLE_III {
        let grid = Grid::new(w, h).unwrap();
        assert_eq!(grid.state_count(), states, "{w}x{h} states");
        assert_eq!(grid.pair_count(), pairs, "{w}x{h} pairs");
    }
    assert_eq!(Grid::new(4, 4).unwrap().state_count(), 805_306_368);
}

#[test]
fn bit_layout_is_dirt_then_arm_sponge_cup_then_held() {
    // 3x1: 3 dirt bits, 2 bits per position, held in bits 9 and 10.
    let grid = Grid::new(3, 1).unwrap();
    let state = State {
        dirty: 0b101,
        arm: 1,
        sponge: 2,
        cup: 1,
        held: Some(Object::Cup),
    };
    let code = 0b101 | 1 << 3 | 2 << 5 | 1 << 7 | 1 << 9;
    assert_eq!(grid.encode(&state), StateCode(code));
    let held_sponge = State {
        held: Some(Object::Sponge),
        sponge: 1,
        ..state
    };
    assert_eq!(grid.encode(&held_sponge).0 >> 9, 2);
    assert_eq!(grid.decode(StateCode(code)), Ok(state));
}

#[test]
fn decode_rejects_unused_codes() {
    let grid = Grid::new(3, 1).unwrap();
    // Arm position 3 does not exist on a 3-cell table.
    assert!(matches!(
        grid.decode(StateCode(3 << 3)),
        Err(GridError::Code { .. })
    ));
    assert!(matches!(
        grid.decode(StateCode(1536)),
        Err(GridError::Code { .. })
    ));
}

#[test]
fn bad_dimensions_are_rejected_with_the_field() {
    let err = Grid::new(0, 2).unwrap_err().to_string();
    assert!(err.contains("width = 0"), "{err}");
    let err = Grid::new(3, 17).unwrap_err().to_string();
    assert!(
        err.contains("height = 17") && err.contains("1 to 16"),
        "{err}"
    );
    assert!(Grid::new(1, 1).is_err());
    assert!(
        Grid::new(8, 8)
            .unwrap_err()
            .to_string()
            .contains("64 cells")
    );
}

#[test]
fn reachable_states_of_3x1_are_counted_by_hand() {
    // Nothing held: 3 arm cells × 6 distinct (cup, sponge) × 8 dirt patterns; holding one
    // object: 3 arm cells × 3 cells of the other × 8, twice.
    let grid = Grid::new(3, 1).unwrap();
    assert_eq!(grid.reachable_states().count(), 144 + 72 + 72);
}

fn any_state(w: u32, h: u32) -> impl Strategy<Value = (Grid, State)> {
    let grid = Grid::new(w, h).unwrap();
    let n = grid.cells() as u8;
    (
        0..=grid.all_dirty(),
        0..n,
        0..n,
        0..n,
        prop_oneof![
            Just(None),
            Just(Some(Object::Cup)),
            Just(Some(Object::Sponge))
        ],
    )
        .prop_map(move |(dirty, arm, cup, sponge, held)| {
            (
                grid,
                State {
                    dirty,
                    arm,
                    cup,
                    sponge,
                    held,
                },
            )
        })
}

proptest! {
    #[test]
    fn encode_decode_round_trip(
        (grid, state) in prop_oneof![
            any_state(3, 1), any_state(7, 1), any_state(2, 2), any_state(3, 2),
            any_state(4, 4), any_state(5, 3), any_state(16, 2),
        ]
    ) {
        let code = grid.encode(&state);
        prop_assert!(code.0 < grid.state_count());
        prop_assert_eq!(grid.decode(code), Ok(state));
        prop_assert_eq!(grid.decode_fields(code), state);
    }

    #[test]
    fn distinct_states_have_distinct_codes(
        (grid, a) in any_state(3, 2), (_, b) in any_state(3, 2)
    ) {
        prop_assert_eq!(a == b, grid.encode(&a) == grid.encode(&b));
    }
}
