import subprocess
import sys

from tests.conftest import REPO


def test_python_m_pedcli_version():
    out = subprocess.run([sys.executable, "-m", "pedcli", "--version"], cwd=REPO,
                         capture_output=True, text=True, check=True)
    assert out.stdout.startswith("pedcli ")


def test_unknown_command_exits_2():
    out = subprocess.run([sys.executable, "-m", "pedcli", "no-such-command"], cwd=REPO,
                         capture_output=True, text=True)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
