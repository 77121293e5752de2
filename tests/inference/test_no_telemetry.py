"""Loading and running a model with the default backend sends nothing anywhere and writes nothing in $HOME.

OpenVINO, the default backend, sends a usage event to Google Analytics and writes
~/intel when imported, unless OPENVINO_TELEMETRY_OPTOUT=1. The load runs in a fresh
process (nothing imported yet, no opt-out inherited) with HOME in an empty folder,
and an audit hook records every name lookup and connection it makes.
"""

import json
import os
import subprocess
import sys

from helpers.demos import square_demo

from tasksuccess.inference.openvino_backend import TELEMETRY_OPT_OUT, opt_out_of_telemetry
from tasksuccess.training import fit

LOAD_AND_PREDICT = """
import atexit, json, sys

network_events = []
NETWORK = ("socket.connect", "socket.getaddrinfo", "socket.gethostbyname", "socket.gethostbyname_ex",
           "socket.gethostbyaddr", "socket.sendto", "socket.sendmsg")
sys.addaudithook(lambda event, args: network_events.append([event, repr(args)]) if event in NETWORK else None)
model, frames, report = sys.argv[1:]

import numpy as np
import tasksuccess as ts

classifier = ts.load(model)
probabilities = classifier.predict_proba(np.load(frames))
result = {"backend": classifier.backend.name, "frames": len(probabilities)}
atexit.register(lambda: open(report, "w").write(json.dumps({**result, "network": network_events})))
"""


def files_under(folder) -> list[str]:
    return sorted(os.path.relpath(os.path.join(root, name), folder)
                  for root, folders, files in os.walk(folder) for name in folders + files)


def test_a_load_with_the_default_backend_opens_no_socket_and_writes_nothing_in_home(tmp_path):
    import numpy as np

    demos = [square_demo(index, frames=12) for index in range(3)]
    fit("fcn", demos, image_size=64, epochs=1, folds=2, progress=False).save(tmp_path / "model")
    np.save(tmp_path / "frames.npy", demos[0].frames[:4])
    home = tmp_path / "home"
    home.mkdir()
    environment = {key: value for key, value in os.environ.items() if key != TELEMETRY_OPT_OUT}
    environment.update(HOME=str(home), TASKSUCCESS_CACHE=str(tmp_path / "cache"))  # the compiled-model cache
    environment.pop("XDG_CACHE_HOME", None)
    report = tmp_path / "report.json"
    subprocess.run([sys.executable, "-c", LOAD_AND_PREDICT, str(tmp_path / "model"), str(tmp_path / "frames.npy"),
                    str(report)], env=environment, check=True, timeout=300)
    result = json.loads(report.read_text())
    assert (result["backend"], result["frames"]) == ("openvino", 4)
    assert result["network"] == []
    assert files_under(home) == []


def test_a_user_who_chose_telemetry_keeps_the_choice(monkeypatch):
    monkeypatch.setenv(TELEMETRY_OPT_OUT, "0")
    opt_out_of_telemetry()
    assert os.environ[TELEMETRY_OPT_OUT] == "0"
    monkeypatch.delenv(TELEMETRY_OPT_OUT)
    opt_out_of_telemetry()
    assert os.environ[TELEMETRY_OPT_OUT] == "1"
