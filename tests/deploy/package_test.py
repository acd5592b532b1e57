#!/usr/bin/python3
"""The Debian package holds what a cell needs and depends on exactly what its programs link.

Run by ctest:  /usr/bin/python3 tests/deploy/package_test.py BUILD_DIR VERSION

Builds the package from the build's CPack configuration into a temporary directory (the one
`tools/make-deb.sh` writes into the build), then reads it back with dpkg-deb:
  - the file is stevedore_<VERSION>_<arch>.deb, its Version is VERSION (CMake's project
    version) and the built `stevedore --version` prints the same;
  - the programs, the systemd unit (starting the packaged daemon), the cell configuration as
    a conffile, the docs the unit points to, the Python client and its stubs are in it;
  - Depends names, for every shared library a packaged program links (DT_NEEDED), the Debian
    package that ships it, and no -dev package; plus the Python client's imports.
The clean-root install (tools/clean-root-test.sh, run by .ci/run) runs what this only reads.
"""
import os
import re
import subprocess
import sys
import tempfile

PROGRAMS = ["stevedore", "stevedore-segmenters", "stevedored"]
FILES = [
    "./usr/bin/stevedore", "./usr/bin/stevedore-segmenters", "./usr/bin/stevedored",
    "./usr/bin/stevedore-client",
    "./usr/lib/stevedore/python/stevedore/v1/service_pb2_grpc.py",
    "./usr/lib/stevedore/python/grpc/health/v1/health_pb2_grpc.py",
    "./usr/lib/systemd/system/stevedored.service",
    "./etc/stevedore/cell.yaml",
    "./usr/share/doc/stevedore/api.md",
    "./usr/share/doc/stevedore/install.md",
    "./usr/share/doc/stevedore/cell.example.yaml",
]
PYTHON_DEPENDS = ["python3", "python3-grpcio", "python3-protobuf"]

failures = []


def check(ok, what):
    if not ok:
        failures.append(what)


def run(*cmd, cwd=None):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("FAIL: %s exited %d:\n%s%s" % (" ".join(cmd), r.returncode, r.stdout, r.stderr))
    return r.stdout


def depends_names(field):
    """The package names of a Depends field (alternatives included, versions dropped)."""
    names = set()
    for clause in field.split(","):
        for alt in clause.split("|"):
            names.add(alt.strip().split(" ")[0])
    return names


def linked_packages(binaries):
    """For each DT_NEEDED library of the binaries: the Debian package that ships it here (None:
    no package does)."""
    paths = {}
    for binary in binaries:
        needed = re.findall(r"\(NEEDED\).*\[(.+)\]", run("readelf", "-d", binary))
        resolved = dict(re.findall(r"^\s*(\S+) => (/\S+)", run("ldd", binary), re.M))
        for lib in needed:
            paths[(os.path.basename(binary), lib)] = os.path.realpath(resolved[lib])
    # Merged /usr: dpkg knows a library by the path its package installed it under. One dpkg -S
    # for all (each call reads the whole database).
    candidates = sorted({c for p in paths.values() for c in (p, re.sub(r"^/usr/lib/", "/lib/", p))})
    r = subprocess.run(["dpkg", "-S"] + candidates, capture_output=True, text=True)
    owner = {}
    for line in r.stdout.splitlines():
        package, path = line.split(": ", 1)
        owner[path] = package.split(":")[0]
    return {key: owner.get(p, owner.get(re.sub(r"^/usr/lib/", "/lib/", p)))
            for key, p in paths.items()}


def main():
    build, version = os.path.abspath(sys.argv[1]), sys.argv[2]
    arch = run("dpkg", "--print-architecture").strip()
    printed = run(os.path.join(build, "apps", "stevedore", "stevedore"), "--version").strip()
    check(printed == "stevedore " + version,
          "stevedore --version prints %r, the project version is %s" % (printed, version))
    with tempfile.TemporaryDirectory(prefix="stevedore_package_test.") as out:
        run("cpack", "--config", os.path.join(build, "CPackConfig.cmake"), "-B", out, cwd=build)
        deb = os.path.join(out, "stevedore_%s_%s.deb" % (version, arch))
        if not os.path.exists(deb):
            print("FAIL: cpack wrote %s, not %s" % (sorted(os.listdir(out)), os.path.basename(deb)))
            return 1
        control = {k: run("dpkg-deb", "-f", deb, k).strip() for k in ("Package", "Version",
                                                                        "Depends")}
        listing = run("dpkg-deb", "-c", deb)
        names = [line.split()[-1] for line in listing.splitlines()]
        with tempfile.TemporaryDirectory(prefix="stevedore_package_ctrl.") as ctrl:
            run("dpkg-deb", "-e", deb, ctrl)
            conffiles = open(os.path.join(ctrl, "conffiles")).read().split() if os.path.exists(
                os.path.join(ctrl, "conffiles")) else []
        with tempfile.TemporaryDirectory(prefix="stevedore_package_unit.") as data:
            run("dpkg-deb", "-x", deb, data)
            unit = open(os.path.join(data, "usr/lib/systemd/system/stevedored.service")).read() \
                if os.path.exists(os.path.join(data, "usr/lib/systemd/system")) else ""

    check(control["Package"] == "stevedore", "Package: %s" % control["Package"])
    check(control["Version"] == version, "Version: %s, want %s" % (control["Version"], version))
    for f in FILES:
        check(f in names, "%s is not in the package" % f)
    check(not [n for n in names if "__pycache__" in n], "the package holds __pycache__")
    check(conffiles == ["/etc/stevedore/cell.yaml"], "conffiles: %s" % conffiles)
    exec_start = re.findall(r"^ExecStart=(\S+)", unit, re.M)
    check(exec_start == ["/usr/bin/stevedored"], "the unit's ExecStart: %s" % exec_start)

    depends = depends_names(control["Depends"])
    dev = sorted(d for d in depends if d.endswith("-dev"))
    check(not dev, "Depends names -dev packages: %s" % dev)
    for p in PYTHON_DEPENDS:
        check(p in depends, "Depends lacks %s (the Python client)" % p)
    binaries = [os.path.join(build, "apps", "stevedored" if p == "stevedored" else "stevedore", p)
                for p in PROGRAMS]
    for (program, lib), package in sorted(linked_packages(binaries).items()):
        check(package is not None, "%s links %s, which no Debian package ships" % (program, lib))
        check(package is None or package in depends,
              "%s links %s (%s), Depends lacks it: %s" % (program, lib, package,
                                                         control["Depends"]))
    for f in failures:
        print("FAIL: " + f)
    print("package_test: %d checks failed; Depends: %s" % (len(failures), control["Depends"]))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
