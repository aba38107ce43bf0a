"""Guards of the supervision and repair runtime: typed collaborators, no probes, no retried
repairs, owned threads, one health verdict, the theory's software atoms, no aliases."""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUNTIME = ("mbd/supervision", "mbd/repair")
#: The parameters and attributes naming the runtime's collaborators: each has a type, never ``Any``.
COLLABORATORS = {"executor", "control", "history", "probe", "report", "stack", "source", "log", "actions"}
#: Reflection that is no probe of a collaborator: reading a dataclass's own fields by name.
REFLECTION = {("mbd/events.py", "f.name")}
#: Threads that must outlive everything, by design (the forking thread of PR_SET_PDEATHSIG).
PROCESS_LONG = {("mbd/repair/local_process.py", "_Spawner")}


@functools.cache
def _parsed(folder: str) -> tuple[tuple[str, ast.Module], ...]:
    return tuple(
        (str(path.relative_to(ROOT)), ast.parse(path.read_text(encoding="utf-8"), str(path)))
        for path in sorted((ROOT / folder).rglob("*.py"))
    )


def _modules(*folders: str) -> dict[str, ast.Module]:
    return {name: tree for folder in folders for name, tree in _parsed(folder)}


def _mentions_any(annotation: ast.expr | None) -> bool:
    if annotation is None:
        return False
    text = ast.unparse(annotation)
    return re.search(r"\bAny\b", text) is not None


def test_no_collaborator_of_the_runtime_is_probed_with_getattr_or_hasattr() -> None:
    probes = []
    for name, tree in _modules(*RUNTIME).items():
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in ("getattr", "hasattr")
            ):
                what = ast.unparse(node.args[1]) if len(node.args) > 1 else ""
                if (name, what) not in REFLECTION:
                    probes.append(f"{name}:{node.lineno}: {ast.unparse(node)}")
    assert probes == []


def test_no_collaborator_of_the_runtime_is_typed_any() -> None:
    untyped = []
    for name, tree in _modules(*RUNTIME).items():
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                arguments = [*node.args.posonlyargs, *node.args.args, *node.args.kwonlyargs]
                untyped += [
                    f"{name}:{node.lineno}: {node.name}({a.arg})"
                    for a in arguments
                    if a.arg in COLLABORATORS and _mentions_any(a.annotation)
                ]
            elif isinstance(node, ast.AnnAssign):
                target = node.target
                attr = (
                    target.attr
                    if isinstance(target, ast.Attribute)
                    else target.id
                    if isinstance(target, ast.Name)
                    else ""
                )
                if attr in COLLABORATORS and _mentions_any(node.annotation):
                    untyped.append(f"{name}:{node.lineno}: {attr}")
    assert untyped == []


def _calls(body: list[ast.stmt]) -> set[str]:
    """What ``body`` calls, the errors it raises left out."""
    raised = {id(c) for s in body for r in ast.walk(s) if isinstance(r, ast.Raise) for c in ast.walk(r)}
    return {ast.unparse(c.func) for s in body for c in ast.walk(s) if isinstance(c, ast.Call) and id(c) not in raised}


def test_a_type_error_is_never_caught_to_call_again() -> None:
    """A ``TypeError`` caught around a call that the handler makes again (a repair run twice)."""
    retried = []
    for name, tree in _modules(*RUNTIME).items():
        for node in ast.walk(tree):
            if not isinstance(node, ast.Try):
                continue
            for handler in node.handlers:
                caught = ast.unparse(handler.type) if handler.type is not None else ""
                if "TypeError" not in caught:
                    continue
                tried, again = _calls(node.body), _calls(handler.body)
                if tried & again:
                    retried.append(f"{name}:{handler.lineno}: {sorted(tried & again)}")
    assert retried == []


def test_every_thread_of_the_runtime_is_kept_to_be_joined() -> None:
    """``threading.Thread(...).start()`` leaves a thread nobody can join."""
    anonymous = []
    for name, tree in _modules(*RUNTIME).items():
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr == "start"
                and isinstance(node.func.value, ast.Call)
                and ast.unparse(node.func.value.func).endswith("Thread")
            ):
                anonymous.append(f"{name}:{node.lineno}")
    assert anonymous == []
    for name, cls in PROCESS_LONG:  # the exception says why it is one
        tree = _modules(str(Path(name).parent))[name]
        found = [n for n in ast.walk(tree) if isinstance(n, ast.ClassDef) and n.name == cls]
        assert found and "never joined" in (ast.get_docstring(found[0]) or "")


def test_the_executor_speaks_in_enums_not_strings() -> None:
    tree = _modules("mbd/repair")["mbd/repair/executor.py"]
    literal = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and ast.unparse(node.func) == "self._step" and len(node.args) > 1:
            if isinstance(node.args[1], ast.Constant):
                literal.append(f"executor.py:{node.lineno}: step {node.args[1].value!r}")
        elif isinstance(node, ast.Assign) and any(ast.unparse(t).endswith("report.outcome") for t in node.targets):
            if isinstance(node.value, ast.Constant):
                literal.append(f"executor.py:{node.lineno}: outcome {node.value.value!r}")
        elif isinstance(node, ast.BinOp) and isinstance(node.right, ast.Constant) and node.right.value == "ped":
            literal.append(f"executor.py:{node.lineno}: a step kind made of strings")
    assert literal == []


def test_a_process_state_is_compared_with_its_enum_never_with_a_string() -> None:
    compared = []
    for name, tree in _modules("mbd", "observers", "robot").items():
        for node in ast.walk(tree):
            if isinstance(node, ast.Compare) and isinstance(node.left, ast.Attribute) and node.left.attr == "state":
                if any(isinstance(c, ast.Constant) and isinstance(c.value, str) for c in node.comparators):
                    compared.append(f"{name}:{node.lineno}: {ast.unparse(node)}")
    assert compared == []


def test_health_is_decided_in_mbd_health_alone() -> None:
    """``assess`` and ``healthy`` are defined once (and ``ComponentStatus.healthy`` for one
    component's processes); any other ``healthy`` asks one of them (or the supervisor that does)."""
    deciding = {("mbd/health.py", "assess"), ("mbd/health.py", "healthy"), ("mbd/repair/process_control.py", "healthy")}
    asking = re.compile(r"\.healthy\b|\bassess\(|\bhealthy\(|\bsupervisor_healthy\(")
    decided = []
    for name, tree in _modules("mbd", "observers", "robot").items():
        for node in ast.walk(tree):
            if not isinstance(node, ast.FunctionDef) or node.name not in ("assess", "healthy"):
                continue
            body = "\n".join(ast.unparse(s) for s in node.body)
            if (name, node.name) not in deciding and not asking.search(body):
                decided.append(f"{name}:{node.lineno}: {node.name}")
    assert decided == []


def test_software_observations_are_the_theorys_never_a_name_prefix() -> None:
    prefix = re.compile(r"""startswith\(\s*["']correct|indexOf\(\s*["']correct["']\s*\)""")
    found = []
    for folder in ("mbd", "observers", "robot"):
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in (".py", ".js") and prefix.search(path.read_text(encoding="utf-8")):
                found.append(str(path.relative_to(ROOT)))
    assert found == []


def test_the_launcher_client_and_protocol_have_one_name_each() -> None:
    assert not (ROOT / "robot/launcher/remote.py").exists()
    assert not (ROOT / "robot/launcher/protocol.py").exists()
    assert not (ROOT / "mbd/supervision/health.py").exists()
    aliases = re.compile(r"\b(RemoteProcessControl|RepairEvent)\b")
    found = []
    for folder in ("mbd", "observers", "robot", "tests", "docs", "bench"):
        for path in sorted((ROOT / folder).rglob("*")):
            if (
                path.suffix in (".py", ".md")
                and path != Path(__file__)
                and aliases.search(path.read_text(encoding="utf-8"))
            ):
                found.append(str(path.relative_to(ROOT)))
    assert found == []
