"""Pool workers: one that dies costs its evaluation at most, and none outlives its driver."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from leg_testbench.optimize.backends import LocalBackend
from leg_testbench.optimize.reaper import descendants, processes


def _kill_once(marker_dir: str, index: int, params):
    """A task whose worker is SIGKILLed (as by the OOM killer) the first time it runs task 1."""
    marker = Path(marker_dir) / f"killed-{index}"
    if index == 1 and not marker.exists():
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return (index, "ok")


def _always_dies(marker_dir: str, index: int, params):
    if index == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.05)
    return (index, "ok")


def test_a_killed_worker_is_replaced_and_its_task_run_again(tmp_path):
    backend = LocalBackend(str(tmp_path), 2, task=_kill_once, died=lambda i, p: (i, "died"))
    try:
        results = sorted(backend.run([(i, {}) for i in range(6)]))
    finally:
        backend.close()
    assert results == [(i, "ok") for i in range(6)]
    assert (tmp_path / "killed-1").exists()


def test_a_task_that_kills_its_worker_twice_gets_the_died_result_and_the_rest_finish(tmp_path):
    backend = LocalBackend(str(tmp_path), 2, task=_always_dies, died=lambda i, p: (i, "died"))
    try:
        results = dict(backend.run([(i, {}) for i in range(5)]))
    finally:
        backend.close()
    assert results == {0: "ok", 1: "ok", 2: "died", 3: "ok", 4: "ok"}


def _children(pid: int) -> list[int]:
    return [p for p, (parent, _) in processes().items() if parent == pid]


def _alive(pid: int) -> bool:
    return pid in processes()  # zombies and dead processes are not in the table


def test_no_worker_outlives_a_sigkilled_driver(tmp_path):
    out = tmp_path / "c"
    driver = subprocess.Popen([sys.executable, "-m", "leg_testbench", "optimize", "int2bot-squat", "--population", "4",
                               "--generations", "50", "--workers", "2", "--duration", "3", "--out", str(out), "--quiet"])
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while time.monotonic() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = _children(driver.pid)
    assert len(workers) >= 2, "the pool did not start"
    time.sleep(1.0)
    driver.kill()
    driver.wait(timeout=10)
    time.sleep(10)
    assert not [w for w in workers if _alive(w)]


def _descendants(pid: int) -> set[int]:
    return set(descendants([pid])) - {pid}


def test_no_ray_process_outlives_a_sigkilled_driver(tmp_path):
    """With --backend ray the driver starts a local Ray (gcs_server, raylet, its workers...); after
    a SIGKILL of the driver, the reaper ends every one of them."""
    pytest.importorskip("ray")
    out = tmp_path / "c"
    driver = subprocess.Popen([sys.executable, "-m", "leg_testbench", "optimize", "int2bot-squat", "--population", "4",
                               "--generations", "50", "--workers", "2", "--duration", "3", "--backend", "ray",
                               "--out", str(out), "--quiet"])
    deadline = time.monotonic() + 120
    ray_processes: set[int] = set()
    while time.monotonic() < deadline and not (out / "evaluations.jsonl").exists():
        time.sleep(0.5)
        ray_processes |= _descendants(driver.pid)
    assert (out / "evaluations.jsonl").exists(), "the Ray campaign did not get going"
    ray_processes |= _descendants(driver.pid)
    assert len(ray_processes) >= 3  # Ray's head processes at least, and the reaper
    driver.kill()
    driver.wait(timeout=10)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and [p for p in ray_processes if _alive(p)]:
        time.sleep(0.5)
    assert not [p for p in ray_processes if _alive(p)]


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_a_serial_campaign_and_scores_no_candidate(signum, tmp_path):
    """With --workers 1 the evaluations run in the driver, whose runner turns a signal into a run
    status: the campaign must still stop (exit 128 + signum, resumable) instead of scoring that
    candidate as the worst and going on."""
    out = tmp_path / "campaign"
    driver = subprocess.Popen([sys.executable, "-m", "leg_testbench.cli", "optimize", "int2bot-squat",
                               "--workers", "1", "--population", "4", "--generations", "50",
                               "--duration", "4", "--quiet", "--out", str(out)],
                              start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    evaluations = out / "evaluations.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and driver.poll() is None:
        if evaluations.exists() and len(evaluations.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    time.sleep(0.3)  # inside the next evaluation's run
    driver.send_signal(signum)
    try:
        _, err = driver.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        driver.kill()
        pytest.fail("the serial campaign went on after the signal")
    assert driver.returncode == 128 + signum, err
    assert "--resume" in err
    assert '"interrupted"' not in evaluations.read_text()
