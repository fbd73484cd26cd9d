"""The README's Python example runs as written."""

import re


def test_the_readme_example_runs(repo):
    text = (repo / "README.md").read_text()
    section = text[text.index("## Python and Gymnasium"):]
    example = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    namespace = {}
    exec(compile(example, "README.md", "exec"), namespace)
    assert namespace["env"].unwrapped.scene.startswith("scenes/3x1.toml")
