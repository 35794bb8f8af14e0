"""The README's Python examples name only what the package has: every `from swarmgnn... import`
resolves, and every keyword a `*Config(...)` call passes is a field of that config."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def imports() -> list[tuple[str, str]]:
    found = []
    for block in python_blocks():
        for node in ast.walk(ast.parse(block)):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("swarmgnn"):
                found += [(node.module, alias.name) for alias in node.names]
    return found


def test_the_readme_has_python_examples() -> None:
    assert python_blocks() and imports()


@pytest.mark.parametrize(("module", "name"), imports())
def test_every_readme_import_exists(module: str, name: str) -> None:
    assert hasattr(importlib.import_module(module), name), f"{module}.{name}"


def test_every_readme_config_keyword_is_a_field() -> None:
    """`XConfig(key=...)` calls in the README pass only fields that the config class declares."""
    namespace: dict[str, object] = {}
    for module, name in imports():
        namespace[name] = getattr(importlib.import_module(module), name)
    checked = 0
    for block in python_blocks():
        for node in ast.walk(ast.parse(block)):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id.endswith("Config"):
                fields = getattr(namespace[node.func.id], "__dataclass_fields__", {})
                for keyword in node.keywords:
                    assert keyword.arg in fields, f"{node.func.id}({keyword.arg}=...)"
                checked += 1
    assert checked
