"""The backend's layers, checked by import-linter (contracts in backend/pyproject.toml): the core
imports no web, database or job code; the graph method uses no cloud code and no orchestration;
synthetic data (actor, workloads) is used by no method or reader code; parameters are a leaf; the command line above the app, HTTP
above the jobs, the jobs above the services, the services above the database, and nothing below
imports what is above it; only the app and the command line import api/, and commands and jobs
never a router; services, jobs and the database import no web framework; the database layer
touches no blob store; no import cycles."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from kgtest import REPO


def _lint(config: Path) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("lint-imports")
    return subprocess.run([str(exe), str(config)], cwd=REPO / "backend", capture_output=True, text=True, timeout=300)


def test_the_import_contracts_hold():
    r = _lint(REPO / "backend" / "pyproject.toml")
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "broken" not in r.stdout.split("Contracts:")[-1].replace("0 broken", "")


def test_a_broken_contract_is_reported(tmp_path):
    # the checker itself: a contract the code cannot keep (the API imports the core) must fail
    cfg = tmp_path / "broken.toml"
    cfg.write_text('[tool.importlinter]\nroot_package = "kinegraph"\n\n[[tool.importlinter.contracts]]\n'
                   'name = "nothing imports the core"\ntype = "forbidden"\nsource_modules = ["kinegraph.api"]\n'
                   'forbidden_modules = ["kinegraph.motion"]\n')
    r = _lint(cfg)
    assert r.returncode != 0 and "BROKEN" in r.stdout
