"""Every Python example the README and the guide mark runnable (a fence `python runnable`) runs
as written, in a scratch folder that holds the repository's scenes; `tabletop docs examples`
finds them, as the Rust tests find the shell ones."""

import json
import os
import subprocess
import sys

import pytest

from conftest import REPO, tabletop_binary


def runnable(language):
    done = subprocess.run(
        [str(tabletop_binary()), "docs", "examples", "--language", language],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout)


def run_python(example, folder):
    (folder / "scenes").symlink_to(REPO / "scenes")
    done = subprocess.run(
        [sys.executable, "-c", example["code"]], cwd=folder, capture_output=True, text=True
    )
    return done


EXAMPLES = runnable("python")


@pytest.mark.parametrize("example", EXAMPLES, ids=[f"{e['page']}:{e['line']}" for e in EXAMPLES])
def test_the_example_runs(example, tmp_path):
    done = run_python(example, tmp_path)
    assert done.returncode == 0, f"{example['page']}:{example['line']}: {done.stderr}"


def test_there_are_examples_and_a_broken_one_fails(tmp_path):
    assert any(e["page"].endswith("README.md") for e in EXAMPLES)
    broken = {"page": "page.md", "line": 3, "code": "import tabletop\ntabletop.trian('3x1')\n"}
    done = run_python(broken, tmp_path)
    assert done.returncode != 0 and "trian" in done.stderr
