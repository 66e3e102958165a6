"""The generators' registry: names, the unknown-name error, and no import circle with the backends."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from opgen_jax.errors import ConfigError
from opgen_jax.generation import GenerationConfig, registry

GEN_DIR = Path(registry.__file__).parent


def _imports(path: Path) -> set[str]:
    """Every `opgen_jax.generation.*` module a file imports, at any depth (functions included)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("opgen_jax.generation"):
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("opgen_jax.generation"))
    return out


def test_every_builtin_is_registered_under_its_name():
    names = registry.generator_names()
    assert {"oracle", "scan", "hull", "external", "partial", "pcd"} <= set(names)
    assert list(names) == sorted(names)


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="unknown generator 'nope'; valid generators: .*external.*hull.*oracle"):
        registry.get_generator("nope", GenerationConfig())


def test_no_import_circle_between_registry_protocol_and_backends():
    reg, proto = _imports(GEN_DIR / "registry.py"), _imports(GEN_DIR / "protocol.py")
    # the registry and the protocol import no backend (the registry loads them by module name)
    for mod in registry.BUILTIN_BACKENDS:
        assert mod not in reg and mod not in proto
    assert not any(m.startswith("opgen_jax.generation.registry") for m in proto)
    # protocol.py imports no generation module at all (but the package's geometry types)
    assert not any(m.startswith("opgen_jax.generation.") for m in proto)


def test_registry_imports_light_and_loads_backends_on_first_lookup():
    code = ("import sys; import opgen_jax.generation.registry as r; "
            "assert 'opgen_jax.generation.hull' not in sys.modules; "
            "r.generator_names(); assert 'opgen_jax.generation.hull' in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_taken_name_is_refused():
    with pytest.raises(ValueError, match="already registered"):
        registry.register_generator("oracle")(lambda cfg, *, task=None, device=None: None)
