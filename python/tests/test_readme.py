"""The README's Python examples run as written (in one namespace, in order, from the
repository root, where they find assets/)."""

import os
import re

from conftest import REPO


def test_readme_examples_run(tmp_path):
    text = (REPO / "python" / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        namespace: dict = {}
        for block in blocks:
            # files the examples write go to a temporary folder
            for name in ('"my-wall.toml"', '"traj.json"'):
                block = block.replace(name, repr(str(tmp_path / name.strip('"'))))
            exec(compile(block, "README.md", "exec"), namespace)
    finally:
        os.chdir(cwd)
