"""Choosing a backend by name: the errors name the bad value, and the default path needs no Ray."""

from __future__ import annotations

import subprocess
import sys

import pytest

from app.batch import BatchError, LocalPool, RayCluster, make_backend


def test_the_names_give_their_backends_and_the_address_comes_from_the_environment() -> None:
    assert isinstance(make_backend("local", environ={}), LocalPool)
    assert make_backend("ray", environ={}).address is None  # a local instance
    assert make_backend("ray", environ={"RAY_ADDRESS": "10.0.0.5:6379"}).address == "10.0.0.5:6379"
    chosen = make_backend("ray", "10.0.0.6:6379", {"RAY_ADDRESS": "10.0.0.5:6379"})
    assert isinstance(chosen, RayCluster) and chosen.address == "10.0.0.6:6379"  # the option wins


def test_an_unknown_backend_is_named_with_the_choices() -> None:
    with pytest.raises(BatchError, match=r"unknown backend 'foo'; choose one of \['local', 'ray'\]"):
        make_backend("foo")


def test_an_address_needs_the_ray_backend() -> None:
    with pytest.raises(
        BatchError, match=r"a Ray address \('10.0.0.5:6379'\) needs the ray backend, not 'local'"
    ):
        make_backend("local", "10.0.0.5:6379")


def test_the_default_path_never_imports_ray() -> None:
    script = (
        "import sys\n"
        "import app.cli\n"
        "from app.experiments.parallel import map_jobs\n"
        "from tests.app.batch.jobs import fail_on_three\n"
        "assert map_jobs(fail_on_three, '', [0, 1], 2, 'jobs') == [0, 1]\n"
        "assert 'ray' not in sys.modules, 'ray was imported'\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr


def test_the_ray_backend_without_ray_says_what_to_install() -> None:
    script = (
        "import sys\n"
        "sys.modules['ray'] = None  # as if it were not installed\n"
        "from app.batch import make_backend\n"
        "make_backend('ray').connect()\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert result.returncode == 1
    assert "BatchError: the ray backend needs the ray package: pip install 'vmp-studio[ray]'" in result.stderr
