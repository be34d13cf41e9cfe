import subprocess
import sys

from tests.conftest import REPO
from tests.helpers import run_process


def test_python_m_pedcli_version():
    out = run_process("--version")
    assert out.returncode == 0 and out.stdout.startswith(b"pedcli ")


def test_unknown_command_exits_2():
    out = run_process("no-such-command")
    assert out.returncode == 2
    assert b"Traceback" not in out.stderr


def test_cli_start_up_does_not_import_the_heavy_libraries():
    # Pipelines start one pedcli process per stage: the CLI must stay cheap to import.
    code = ("import sys, pedcli.cli; heavy = [m for m in ('sklearn', 'scipy', 'matplotlib', "
            "'filterpy', 'dask', 'skops', 'pandas') if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == ""
