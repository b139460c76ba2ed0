"""The set-up's launcher check (.ci/is_hydra): MPICH's own hydra passes it,
another launcher does not, and a launcher that goes on writing after
"HYDRA" passes it too (the pipeline the set-up used before failed there
under pipefail: grep -q exits at the match and the writer dies of SIGPIPE)."""
import shutil
import subprocess

import pytest

from conftest import ROOT

CHECK = ROOT / ".ci" / "is_hydra"


def fake(tmp_path, name, text_lines):
    path = tmp_path / name
    body = "\n".join(f"echo '{t}'" for t in text_lines)
    path.write_text(f"#!/bin/sh\n{body}\nyes 'more version text' | head -c 2000000\n")
    path.chmod(0o755)
    return path


@pytest.mark.skipif(not shutil.which("mpiexec.mpich"), reason="MPICH's launcher is not installed")
def test_mpich_hydra_passes():
    assert subprocess.run(["bash", CHECK, "mpiexec.mpich"]).returncode == 0


def test_other_launcher_fails_and_a_chatty_hydra_passes(tmp_path):
    other = fake(tmp_path, "orterun", ["mpirun (Open MPI) 4.1.4"])
    chatty = fake(tmp_path, "hydra", ["HYDRA build details:", "    Version: 4.0.2"])
    assert subprocess.run(["bash", CHECK, other]).returncode == 1
    assert subprocess.run(["bash", CHECK, chatty]).returncode == 0
    # the negative control: the old pipeline misreads the chatty hydra
    old = subprocess.run(["bash", "-c", f"set -o pipefail; {chatty} --version | grep -q HYDRA"])
    assert old.returncode != 0
    assert subprocess.run(["bash", CHECK, tmp_path / "missing"]).returncode == 1
