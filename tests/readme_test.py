#!/usr/bin/python3
"""The README runs verbatim: its ```sh blocks, in order, against the built binaries.

Run by ctest:  /usr/bin/python3 tests/readme_test.py SOURCE_DIR BUILD_DIR

Each block runs in one `bash -e -o pipefail` in a fresh temporary directory that looks like a
checkout (every top-level entry of SOURCE_DIR linked in, `build` linked to BUILD_DIR), so the
README's relative paths (build/..., tools/..., out/...) work and its outputs stay out of the
tree. A command that fails fails the test, naming the block and the line. The promises the
README makes in its comments are checked as well (EXPECT below). The first block is skipped:
it installs Debian packages and builds (deploy/setup.sh) and runs the whole suite, this test
included.
"""
import fcntl
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

# (a text of the block, a line its output must contain): what the README's comments say the
# commands show. A README without the text fails too: the example was dropped or rewritten.
EXPECT = [
    ("tools/stevedore_client.py --wait", r"^SERVING$"),
    ("--explain", r"^  miss: box 15, .*\n  miss: box 23, "),
    ("--compare", r"^\| a \| 51 \| 48 \| 0 \| 3 \|"),  # stored, now, added, removed
    ("--compare", r"^exit 3$"),
    ("kill %1", r'"event":"stopped"'),  # SIGTERM: clean shutdown
]
SKIP_FIRST_BECAUSE = ("installs Debian packages and builds (deploy/setup.sh), then runs the "
                      "whole test suite, which includes this test")
BLOCK_TIMEOUT_S = 120
SETTLE_S = 30


def sh_blocks(readme):
    """The ```sh blocks of the README: (line of the fence, text)."""
    blocks, current, start = [], None, 0
    for n, line in enumerate(readme.splitlines(), 1):
        if current is None and line.strip() == "```sh":
            current, start = [], n
        elif current is not None and line.strip() == "```":
            blocks.append((start, "\n".join(current) + "\n"))
            current = None
        elif current is not None:
            current.append(line)
    if current is not None:
        raise SystemExit("README.md:%d: ```sh block not closed" % start)
    return blocks


def checkout_like(source, build, where):
    for name in os.listdir(source):
        if name in (".git", "out") or name.startswith("build"):
            continue
        os.symlink(os.path.join(source, name), os.path.join(where, name))
    os.symlink(build, os.path.join(where, "build"))


def run_block(text, first_line, cwd, log):
    """Exit code and output of one block. A failing command prints its README line (the
    trap's own line shifts LINENO by one). Processes the block started in the background
    are given SETTLE_S to end after it (a daemon stopped by `kill %1` shuts down), then
    killed: a block that fails half-way leaves none behind."""
    trap = ("trap 'echo \"README.md:$((LINENO + %d)): exit $?\"' ERR\n" % first_line)
    with open(log, "w+") as out:
        proc = subprocess.Popen(["bash", "-e", "-o", "pipefail", "-c", trap + text], cwd=cwd,
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            code = proc.wait(timeout=BLOCK_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            code = None
        deadline = time.monotonic() + (SETTLE_S if code == 0 else 0)
        while True:
            try:
                os.killpg(proc.pid, 0 if time.monotonic() < deadline else signal.SIGKILL)
            except ProcessLookupError:
                break  # the group is empty
            if time.monotonic() >= deadline:
                if code == 0:
                    code = "0, but processes it started were still running after %d s" % SETTLE_S
                break
            time.sleep(0.05)
        if code is None:
            proc.wait()
        out.seek(0)
        text_out = out.read()
    if code is None:
        text_out += "\n(timed out after %d s)\n" % BLOCK_TIMEOUT_S
    return code, text_out


def service_port_free():
    """Whether the README's daemon can listen on its default 127.0.0.1:50051 (gRPC sets
    SO_REUSEADDR too, so a port in TIME_WAIT counts as free)."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", 50051))
            return True
        except OSError:
            return False


def main():
    source, build = (os.path.abspath(p) for p in sys.argv[1:3])
    with open(os.path.join(source, "README.md")) as f:
        blocks = sh_blocks(f.read())
    if not blocks or "deploy/setup.sh" not in blocks[0][1]:
        print("README.md: the first ```sh block is no longer the setup block; update the skip")
        return 1
    failures = []
    for text, _ in EXPECT:
        if not any(text in b for _, b in blocks):
            failures.append("README.md no longer has a block with '%s'" % text)
    root = tempfile.mkdtemp(prefix="stevedore_readme_")
    work, logs = os.path.join(root, "checkout"), os.path.join(root, "logs")
    os.makedirs(work)
    os.makedirs(logs)
    try:
        checkout_like(source, build, work)
        print("block 1 (README.md:%d) skipped: %s" % (blocks[0][0], SKIP_FIRST_BECAUSE))
        for k, (line, text) in enumerate(blocks[1:], 2):
            lock = None
            if "stevedored" in text and "--listen" not in text:
                # The daemon takes the fixed default port: another checkout's suite running
                # this test at the same time waits for it here (the block lasts seconds).
                lock = open(os.path.join(tempfile.gettempdir(), "stevedore_readme_50051.lock"),
                            "w")
                fcntl.flock(lock, fcntl.LOCK_EX)
                if not service_port_free():
                    failures.append("block %d (README.md:%d) needs 127.0.0.1:50051, which "
                                    "another program is listening on" % (k, line))
                    break
            t0 = time.monotonic()
            try:
                code, out = run_block(text, line - 1, work,
                                      os.path.join(logs, "block%d.log" % k))
            finally:
                if lock:
                    lock.close()
            took = time.monotonic() - t0
            print("block %d (README.md:%d): exit %s, %.1f s" % (k, line, code, took))
            if code != 0:
                failures.append("block %d (README.md:%d) failed with exit %s:\n%s\n--- output "
                                "(last 40 lines):\n%s" % (k, line, code, text,
                                                         "\n".join(out.splitlines()[-40:])))
                break  # the later blocks use what this one makes
            for needle, pattern in EXPECT:
                if needle in text and not re.search(pattern, out, re.M):
                    failures.append("block %d (README.md:%d): no line matching '%s' in its "
                                    "output (the README promises it):\n%s" %
                                    (k, line, pattern, "\n".join(out.splitlines()[-40:])))
    finally:
        shutil.rmtree(root, ignore_errors=True)
    for f in failures:
        print("FAIL: " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
