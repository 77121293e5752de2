"""threads="auto": the cores this process may use, less those other processes keep busy."""

import pytest

from tasksuccess.core import hardware


@pytest.mark.parametrize("cores, load, free", [(4, 0.0, 4), (4, 1.2, 3), (4, 2.6, 1), (2, 5.0, 1), (2, 0.4, 2)])
def test_free_cores_are_the_usable_ones_less_the_load_and_never_none(monkeypatch, cores, load, free):
    monkeypatch.setattr(hardware, "usable_cores", lambda: cores)
    assert hardware.free_cores(load) == free


def test_a_cgroup_quota_caps_the_usable_cores(tmp_path, monkeypatch):
    (tmp_path / "cpu.max").write_text("150000 100000\n")
    assert hardware.cgroup_cpu_quota(tmp_path) == 1.5
    (tmp_path / "cpu.max").write_text("max 100000\n")
    assert hardware.cgroup_cpu_quota(tmp_path) is None
    (tmp_path / "cpu.max").unlink()
    (tmp_path / "cpu").mkdir()
    (tmp_path / "cpu" / "cpu.cfs_quota_us").write_text("-1\n")
    (tmp_path / "cpu" / "cpu.cfs_period_us").write_text("100000\n")
    assert hardware.cgroup_cpu_quota(tmp_path) is None
    (tmp_path / "cpu" / "cpu.cfs_quota_us").write_text("100000\n")
    assert hardware.cgroup_cpu_quota(tmp_path) == 1.0
    monkeypatch.setattr(hardware, "cgroup_cpu_quota", lambda: 1.0)
    assert hardware.usable_cores() == 1


def test_the_busy_threads_are_the_median_runnable_count_less_this_one(tmp_path):
    loadavg = tmp_path / "loadavg"
    loadavg.write_text("0.50 0.40 0.30 3/412 12345\n")
    assert hardware.busy_elsewhere(samples=3, interval=0, loadavg=loadavg) == 2.0
    loadavg.write_text("garbage")
    assert hardware.busy_elsewhere(samples=3, interval=0, loadavg=loadavg) >= 0.0  # the load average instead
