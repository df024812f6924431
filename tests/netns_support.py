"""Servers in tests (a Ray cluster) run in a private network namespace with only loopback up.

Ray binds to the machine's address and probes a public one to find it, so its driver runs under
``unshare --net`` with ``lo`` up: all cluster traffic stays on 127.0.0.1 and nothing leaves the box.
"""

import os
import shlex
import shutil
import subprocess

import pytest


def namespace_available() -> bool:
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return False
    probe = subprocess.run(["unshare", "--net", "ip", "link", "set", "lo", "up"], capture_output=True)
    return probe.returncode == 0


needs_namespace = pytest.mark.skipif(not namespace_available(),
                                     reason="needs `unshare --net` (root) to keep Ray's traffic on loopback")


def run_loopback_only(args: list[str], env: dict[str, str] | None = None, cwd=None,
                      timeout: float = 900) -> subprocess.CompletedProcess:
    """``args`` in a new network namespace with only ``lo`` up, Ray telemetry off."""
    script = f"ip link set lo up && exec {shlex.join(args)}"
    full_env = {**os.environ, **(env or {}), "RAY_USAGE_STATS_ENABLED": "0"}
    return subprocess.run(["unshare", "--net", "sh", "-c", script], capture_output=True, text=True, env=full_env,
                          cwd=cwd, timeout=timeout)
