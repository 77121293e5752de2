"""What importing the package does before anything else: PyTorch's OpenMP threads set to wait passively."""

import os
import subprocess
import sys

import pytest

# Records OMP_WAIT_POLICY at the moment torch is first imported, which is when libgomp reads it.
SEEN_BY_TORCH = """
import os, sys
class Watch:
    def find_spec(self, name, path=None, target=None):
        if name == "torch":
            print("at torch:", os.environ.get("OMP_WAIT_POLICY"))
            sys.meta_path.remove(self)
        return None
sys.meta_path.insert(0, Watch())
import tasksuccess
"""


def seen_by_torch(**environment) -> str:
    env = {key: value for key, value in os.environ.items() if key != "OMP_WAIT_POLICY"}
    result = subprocess.run([sys.executable, "-c", SEEN_BY_TORCH], env={**env, **environment}, capture_output=True,
                            text=True, check=True)
    return result.stdout.strip()


@pytest.mark.parametrize("users, seen", [(None, "PASSIVE"), ("ACTIVE", "ACTIVE")])
def test_torch_loads_with_passive_waiting_unless_the_user_chose(users, seen):
    assert seen_by_torch(**({"OMP_WAIT_POLICY": users} if users else {})) == f"at torch: {seen}"
