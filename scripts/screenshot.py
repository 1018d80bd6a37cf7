#!/usr/bin/env python3
"""Headless screenshot of a recording, taken once the viewer has loaded the whole file.

Usage: python3 scripts/screenshot.py REC.rrd OUT.png [--size 1600x900] [--wait 20]

`rerun --screenshot-to` shoots after a fixed number of frames, which on a loaded machine
can come before a large recording has finished loading (half the runs of a comparison are
then missing). This script starts the headless viewer (rerun-sdk 0.36.3, with a gRPC
server on a local port), waits, and asks it for the screenshot through
`rerun.experimental.ViewerClient`. Needs `pip install rerun-sdk==0.36.3` and, for the
software renderer, `apt-get install libvulkan1 mesa-vulkan-drivers`.
"""

import argparse
import os
import shutil
import subprocess
import sys
import time

from rerun.experimental import ViewerClient


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("rrd")
    ap.add_argument("out")
    ap.add_argument("--size", default="1600x900")
    ap.add_argument("--wait", type=float, default=20.0, help="seconds to let the file load")
    ap.add_argument("--port", type=int, default=9877)
    a = ap.parse_args()
    rerun = shutil.which("rerun") or os.path.join(os.path.dirname(sys.executable), "rerun")
    env = dict(os.environ, RUST_LOG="error")
    viewer = subprocess.Popen(
        [rerun, "--headless", "--bind", "127.0.0.1", "--port", str(a.port),
         "--window-size", a.size, a.rrd],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(a.wait)
        client = ViewerClient(f"rerun+http://127.0.0.1:{a.port}/proxy")
        client.save_screenshot(os.path.abspath(a.out))
        time.sleep(2.0)
    finally:
        viewer.terminate()
        viewer.wait(timeout=10)
    return 0 if os.path.exists(a.out) else 1


if __name__ == "__main__":
    sys.exit(main())
