"""The layout of the package: no import cycle between its parts, no stage importing a sibling,
export without torch. Imports are read from the source (function-local ones included)."""

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "lgnprep"
#: Stages that must not know each other: each only declares what its shards hold.
SIBLING_STAGES = ("fields", "render")


def _unit(module):
    """``lgnprep.fields.sample`` -> ``fields``; top-level modules are units of their own."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def import_graph():
    """``{unit: {units it imports}}`` over every module of the package."""
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE.parent).with_suffix("")
        module = ".".join(relative.parts[:-1] if relative.name == "__init__" else relative.parts)
        unit = _unit(module)
        targets = graph.setdefault(unit, set())
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
            for name in names:
                if name.startswith("lgnprep.") and _unit(name) != unit:
                    if (PACKAGE / Path(*name.split(".")[1:])).with_suffix(".py").exists() or \
                            (PACKAGE / Path(*name.split(".")[1:])).is_dir():
                        targets.add(_unit(name))
    return graph


def _cycles(graph):
    """Strongly connected components with more than one unit (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in graph.get(node, ()):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = set()
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.add(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_the_graph_is_read_from_the_source():
    graph = import_graph()
    assert {"geometry", "io", "run", "fields", "render", "outfits", "garments", "net", "cli"} <= set(graph)
    assert "io" in graph["fields"] and "run" in graph["render"]  # the shard runner serves both


def test_no_import_cycle_between_subpackages():
    assert _cycles(import_graph()) == []


def test_the_cycle_check_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_sibling_stages_do_not_import_each_other():
    graph = import_graph()
    for stage in SIBLING_STAGES:
        others = set(SIBLING_STAGES) - {stage}
        assert not graph[stage] & others, (stage, graph[stage])


def test_the_core_knows_nothing_of_the_stages():
    graph = import_graph()
    for core in ("geometry", "io", "run", "conventions", "errors", "categories", "config", "names"):
        assert not graph[core] & {"garments", "outfits", "fields", "render", "net", "cli", "pipeline", "export"}, \
            (core, graph[core])


def test_export_and_the_cli_import_without_torch():
    code = ("import sys; sys.modules['torch'] = None\n"
            "import lgnprep.export, lgnprep.cli\n"
            "try:\n    lgnprep.cli.main(['export', '--help'])\n"
            "except SystemExit as done:\n    assert done.code == 0\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


#: The mesh-mesh queries, defined in geometry/contact.py only.
CONTACT_NAMES = {"Surface", "distance_to", "truly_inside", "crossing_edges", "penetration"}
#: Ray casting, used through geometry/ only.
RAY_MODULES = ("lgnprep.geometry.rays", "embreex", "trimesh.ray")


def _modules():
    for path in PACKAGE.rglob("*.py"):
        yield path.relative_to(PACKAGE).as_posix(), ast.parse(path.read_text())


def test_geometry_holds_every_mesh_mesh_query():
    for name, tree in _modules():
        if name.startswith("geometry/"):
            continue
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.col_offset == 0:
                assert node.name not in CONTACT_NAMES, f"{name} defines {node.name}: it belongs in geometry/contact.py"
            imported = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                        else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for module in imported:
                assert not module.startswith(RAY_MODULES), f"{name} imports {module}: cast rays through geometry/"


def test_the_rule_finds_a_query_outside_geometry(tmp_path):
    tree = ast.parse("import embreex\n\ndef penetration(a, b):\n    pass\n")
    names = {node.name for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}
    imports = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    assert names & CONTACT_NAMES and any(m.startswith(RAY_MODULES) for m in imports)


def test_stage_modules_take_their_config_once():
    """A stage takes its section (a dataclass) and a RunnerOptions, not the runner's fields one
    by one; the runner refuses a section that is not its stage's dataclass."""
    import inspect

    import pytest

    from lgnprep.fields.stage import FIELDS, sample_fields
    from lgnprep.render.stage import render_views
    from lgnprep.run.stage import RunnerOptions, run_stage

    runner_fields = set(RunnerOptions.__dataclass_fields__)
    for function in (sample_fields, render_views):
        parameters = list(inspect.signature(function).parameters)
        assert parameters[:5] == ["outfits", "out", "config", "runner", "seed"], parameters
        assert not runner_fields & set(parameters), (function.__name__, parameters)
    with pytest.raises(TypeError, match="config must be a SampleFieldsConfig"):
        run_stage(FIELDS, [], "unused", {"surface_count": 8})


def test_run_file_names_are_spelled_once():
    """Every folder and file name of lgnprep/names.py is written there only: the stages, the
    pipeline and report.html use the constants (a literal elsewhere goes stale on a rename)."""
    from lgnprep import names

    spelled = {value for key, value in vars(names).items() if key.isupper() and isinstance(value, str)
               and "." in value}
    assert {"combine_summary.json", "eval.json", "metrics.csv", "report.html"} <= spelled
    for name, tree in _modules():
        if name == "names.py":
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert node.value not in spelled, f"{name} spells {node.value!r}: use lgnprep.names"
                assert not node.value.endswith(("_config.yaml", "_config.json")), \
                    f"{name} spells {node.value!r}: use lgnprep.names.resolved_config"
