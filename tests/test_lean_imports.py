"""What a long-running process imports: a supervisor or a robot service holds only what it uses.

Memory and start-up time of ``mbd supervise`` and of every restarted service depend on
it (a restart waits for the service's imports).  Each check runs in a fresh interpreter.
"""

from __future__ import annotations

import functools
import subprocess
import sys

import pytest

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@functools.cache  # the bare interpreter's modules: one probe for all the tests
def _modules(code: str, names: str) -> frozenset[str]:
    probe = f"{code}\nimport sys\nprint(' '.join(sorted({names})))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True)
    return frozenset(done.stdout.split())


def loaded_by(code: str, names: str = "sys.modules") -> set[str]:
    """What ``code`` loads beyond what this interpreter holds before running any code.

    A site's start-up hooks (``.pth`` files in an interpreter shared with other tools, such
    as one that imports ``certifi`` and with it ``importlib.resources``) load modules in
    every process: they are the machine's, not ours, and are left out.
    """
    return set(_modules(code, names) - _modules("pass", names))


def modules_after(code: str) -> set[str]:
    # top-level names, and ``mbd.observers``/``mbd.robot`` for the folders installed under mbd
    return loaded_by(
        code,
        "{'.'.join(m.split('.')[:2]) if m.split('.')[:2] in (['mbd', 'observers'], ['mbd', 'robot']) "
        "else m.split('.')[0] for m in sys.modules}",
    )


def test_importing_mbd_does_not_load_the_engine():
    loaded = modules_after("import mbd")
    assert not loaded & {"networkx", "pysat", "lxml"}


def test_the_engine_names_still_resolve_on_first_use():
    loaded = modules_after(
        "import mbd\nassert mbd.Diagnoser.__name__ == 'Diagnoser' and callable(mbd.load_model)\n"
        "mbd.Diagnoser(mbd.load_model('sam_models/msl.xml')).diagnose({})"
    )
    assert "pysat" in loaded  # a small Horn model goes to python-sat by default


@pytest.mark.parametrize(
    "command, never",
    [
        ("supervise", {"cryptography", "pddl", "lark", "rich", "networkx"}),
        ("diagnose", {"cryptography", "pddl", "lark", "networkx"}),  # it prints with rich
    ],
)
def test_a_command_loads_only_its_own_module(command, never):
    loaded = modules_after(f"from mbd.cli.main import build_parser\nbuild_parser([{command!r}, '--help'])")
    assert not loaded & never


def test_a_robot_service_does_not_load_the_diagnosis_engine():
    loaded = modules_after("import mbd.robot.services.base, mbd.robot.services.mo")
    assert not loaded & {"networkx", "pysat", "lxml", "cryptography"}


#: What a supervisor of msl.xml with the hub's observer agent imports to start and to diagnose.
SUPERVISOR_RUN = (
    "from mbd.cli.main import build_parser\nbuild_parser(['supervise', '--help'])\n"
    "import mbd.supervision.loop, mbd.repair.executor, mbd.repair.zenoh_control, mbd.observers.agent_source\n"
    # what run() imports once it supervises: the stack's identity, reachability, health
    "import mbd.repair.stack, mbd.supervision.reachability, mbd.health\n"
    "mbd.repair.stack.new_identity()\n"
    "from mbd.models.reader import load_model\nfrom mbd.supervision.supervisor import Supervisor\n"
    "sup = Supervisor(load_model('sam_models/msl.xml'), emit=lambda e: None)\n"
    "assert sup.diagnoser.diagnose({'correct(MotionDelta)': False}).diagnoses"
)


def test_a_supervisor_of_a_horn_model_with_an_observer_agent_loads_no_c_solver_and_no_openssl():
    loaded = modules_after(SUPERVISOR_RUN)
    assert not loaded & {"pysat", "_hashlib", "secrets", "networkx", "cryptography", "email"}
    assert "mbd.observers" in loaded


def test_a_supervisor_loads_what_it_uses_now_and_then_only_on_first_use() -> None:
    # temporary files (history, settings), compressed inputs, package resources, the socket
    # module (systemd's notify socket) and active tests for a model without any: about 3 MB
    # of the supervisor's resident memory (docs/supervisor.md); lzma comes with argparse's shutil
    loaded = loaded_by(SUPERVISOR_RUN)
    assert not loaded & {
        "tempfile",
        "gzip",
        "zipfile",
        "socket",
        "importlib.resources",
        "mbd.supervision.active_tests",
        # logged only on a failure, used only by value models, a repair's attempt number:
        # 1.3 MB of the supervisor's resident memory together (docs/supervisor.md)
        "logging",
        "fractions",
        "decimal",
        "mbd.provers.values",
        "uuid",
    }
