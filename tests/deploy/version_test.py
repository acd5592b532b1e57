#!/usr/bin/python3
"""One version everywhere: the package's, `--version`'s and GetStatus's.

Run by ctest:  /usr/bin/python3 tests/deploy/version_test.py SOURCE_DIR BUILD_DIR VERSION

VERSION is CMake's project(VERSION), which names the .deb (tests/deploy/package_test.py).
Starts the built stevedored on a free loopback port and asks it with the Python client
(tools/stevedore_client.py status): GetStatus.version must be VERSION, as `stevedore --version`
and `stevedored --version` print it.
"""
import json
import os
import re
import subprocess
import shutil
import sys
import tempfile
import time


def main():
    source, build, version = sys.argv[1], os.path.abspath(sys.argv[2]), sys.argv[3]
    failures = []
    for name, path in (("stevedore", "apps/stevedore/stevedore"),
                       ("stevedored", "apps/stevedored/stevedored")):
        out = subprocess.run([os.path.join(build, path), "--version"], capture_output=True,
                             text=True).stdout.strip()
        if out != "%s %s" % (name, version):
            failures.append("%s --version prints %r, want %r" % (name, out, name + " " + version))
    log_path = os.path.join(tempfile.mkdtemp(prefix="stevedore_version_test."), "stevedored.log")
    with open(log_path, "w") as log:
        daemon = subprocess.Popen([os.path.join(build, "apps/stevedored/stevedored"), "--listen",
                                   "127.0.0.1:0", "--source", "simulator:default"],
                                  stdout=subprocess.DEVNULL, stderr=log)
    try:
        port, deadline = None, time.monotonic() + 30
        while port is None and time.monotonic() < deadline and daemon.poll() is None:
            m = re.search(r'"event":"listening".*"port":(\d+)', open(log_path).read())
            port = m.group(1) if m else time.sleep(0.05)
        if port is None:
            print("FAIL: stevedored logged no port:\n" + open(log_path).read())
            return 1
        r = subprocess.run(["/usr/bin/python3", os.path.join(source, "tools/stevedore_client.py"),
                            "--build", build, "--connect", "127.0.0.1:" + port, "--wait", "30",
                            "status"], capture_output=True, text=True, timeout=60)
        if r.returncode != 0:
            failures.append("stevedore_client.py status exited %d: %s" % (r.returncode, r.stderr))
        else:
            status = json.loads(r.stdout)
            if status.get("version") != version:
                failures.append("GetStatus.version is %r, want %r: %s" %
                                (status.get("version"), version, r.stdout))
    finally:
        daemon.terminate()
        daemon.wait(timeout=60)
        shutil.rmtree(os.path.dirname(log_path))
    for f in failures:
        print("FAIL: " + f)
    print("version_test: %d checks failed" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
