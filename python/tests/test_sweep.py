"""`python -m tabletop.sweep` (here with local processes; the Ray cluster test needs Ray): its
report is byte-identical to the command line's `tabletop reproduce` with the same options."""

from tabletop import sweep as tabletop_sweep

OPTIONS = ["--sizes", "3x1,2x2", "--seeds", "2", "--episodes", "120", "--learned", "mlp",
           "--learned-sizes", "3x1", "--model-steps", "30"]


def test_a_local_sweep_writes_the_reproduce_report(cli, tmp_path):
    out = tmp_path / "sweep"
    assert tabletop_sweep.main(["--out", str(out), "--tasks", "3", *OPTIONS]) == 0
    cli("reproduce", "--out", str(tmp_path / "cli"), *OPTIONS)
    for name in ("report.md", "report.json"):
        assert (out / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    # Each run saved as the command line saves it.
    ours = sorted(p.name for p in (out / "runs").glob("*.json"))
    assert ours and ours == sorted(p.name for p in (tmp_path / "cli" / "runs").glob("*.json"))
    for name in ours:
        assert (out / "runs" / name).read_bytes() == (tmp_path / "cli" / "runs" / name).read_bytes()


def test_a_sweep_goes_on_from_the_runs_already_saved(cli, tmp_path):
    out = tmp_path / "sweep"
    cli("reproduce", "--out", str(out), "--shard", "1/2", *OPTIONS)
    saved = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
    assert tabletop_sweep.main(["--out", str(out), *OPTIONS]) == 0
    # The command line's runs were taken as they were, and the rest added.
    for name, data in saved.items():
        assert (out / "runs" / name).read_bytes() == data
    cli("reproduce", "--out", str(tmp_path / "cli"), *OPTIONS)
    assert (out / "report.json").read_bytes() == (tmp_path / "cli" / "report.json").read_bytes()


def test_bad_options_are_one_clear_error(tmp_path, capsys):
    assert tabletop_sweep.main(["--out", str(tmp_path / "x"), "--sizes", "9x9", "--learned", "none"]) == 2
    assert "unknown table size `9x9`" in capsys.readouterr().err
