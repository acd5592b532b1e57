#!/usr/bin/python3
"""A small command-line client for stevedored (docs/api.md), for commissioning and scripts.

  /usr/bin/python3 tools/stevedore_client.py [--connect HOST:PORT] [--build DIR]
                                             [--wait SECONDS] COMMAND
  COMMAND: health | status | trigger | detect SCAN.ply | watch [N] | segmenters | config

--wait SECONDS: a daemon that is still starting is waited for: the health check is retried
until it answers (whatever its status) or SECONDS have passed (then exit 1), and only then
does COMMAND run. Scripts start stevedored and the client together without a sleep.

Uses Debian's python3-grpcio and the stubs generated in the build (build/proto/python); the
installed client (/usr/bin/stevedore-client, docs/install.md) uses the installed stubs
(/usr/lib/stevedore/python) unless --build is given.
Results are printed as JSON (protobuf's JSON mapping). Exit code 0 on success, 1 on an RPC
error (the status and message on stderr), 2 on bad usage.
"""
import argparse
import math
import os
import struct
import sys

here = os.path.dirname(os.path.abspath(__file__))


def stubs_dir(build):
    """BUILD/proto/python; without --build, the checkout's build or else the installed stubs
    (<prefix>/lib/stevedore/python beside <prefix>/bin/stevedore-client)."""
    if build is not None:
        return os.path.join(os.path.abspath(build), "proto", "python")
    checkout = os.path.join(here, "..", "build", "proto", "python")
    installed = os.path.join(here, "..", "lib", "stevedore", "python")
    return installed if not os.path.isdir(checkout) and os.path.isdir(installed) else checkout


def load_stubs(stubs):
    sys.path.insert(0, stubs)
    import grpc
    grpc.__path__.append(os.path.join(stubs, "grpc"))
    from grpc.health.v1 import health_pb2, health_pb2_grpc
    from stevedore.v1 import scan_pb2, service_pb2, service_pb2_grpc
    return grpc, health_pb2, health_pb2_grpc, scan_pb2, service_pb2, service_pb2_grpc


def read_ply(path, scan_pb2):
    """Binary little-endian PLY with float x y z, optional float intensity, optional int row
    col (what `stevedore simulate` and the recorder write)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode(errors="replace").splitlines()
    if "format binary_little_endian 1.0" not in header:
        raise ValueError("%s: only binary_little_endian PLY is read by this tool" % path)
    n, props, in_vertex = 0, [], False
    for line in header:
        w = line.split()
        if w[:2] == ["element", "vertex"]:
            n, in_vertex = int(w[2]), True
        elif w[:1] == ["element"]:
            in_vertex = False
        elif w[:1] == ["property"] and in_vertex:
            props.append((w[1], w[2]))
    codes = {"float": "f", "int": "i", "uint": "I", "double": "d", "uchar": "B", "ushort": "H"}
    fmt = "<" + "".join(codes[t] for t, _ in props)
    names = [p for _, p in props]
    rows = cols = 0
    for line in header:
        if line.startswith("comment stevedore_grid"):
            rows, cols = map(int, line.split()[2:4])
    organised = rows > 0 and "row" in names and "col" in names
    size = rows * cols if organised else n
    xyz = [math.nan] * (3 * size)
    inten = [0.0] * size if "intensity" in names else []
    ix, iy, iz = names.index("x"), names.index("y"), names.index("z")
    ii = names.index("intensity") if inten else -1
    ir, ic = (names.index("row"), names.index("col")) if organised else (-1, -1)
    for k, v in enumerate(struct.iter_unpack(fmt, data[end:end + struct.calcsize(fmt) * n])):
        i = v[ir] * cols + v[ic] if organised else k
        xyz[3 * i:3 * i + 3] = (v[ix], v[iy], v[iz])
        if inten:
            inten[i] = v[ii]
    return scan_pb2.Scan(frame_id="sensor", rows=rows if organised else 1,
                         cols=cols if organised else n, xyz_m=xyz, intensity=inten)


def chunks(scan, scan_pb2, per_chunk=65536):
    n = scan.rows * scan.cols
    for first in range(0, n, per_chunk):
        count = min(per_chunk, n - first)
        c = scan_pb2.ScanChunk(first_point=first, xyz_m=scan.xyz_m[3 * first:3 * (first + count)])
        if scan.intensity:
            c.intensity.extend(scan.intensity[first:first + count])
        if first == 0:
            c.header.frame_id, c.header.rows, c.header.cols = scan.frame_id, scan.rows, scan.cols
            c.header.has_intensity = bool(scan.intensity)
        yield c


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--connect", default="127.0.0.1:50051")
    ap.add_argument("--build", default=None)
    ap.add_argument("--set", action="append", default=[], metavar="STAGE.FIELD=VALUE")
    ap.add_argument("--parameter-set", default="")
    ap.add_argument("--wait", type=float, default=0, metavar="SECONDS",
                    help="retry the health check until the daemon answers, at most SECONDS")
    ap.add_argument("command", choices=["health", "status", "trigger", "detect", "watch",
                                        "segmenters", "config"])
    ap.add_argument("args", nargs="*")
    opt = ap.parse_args()
    grpc, health_pb2, health_pb2_grpc, scan_pb2, pb, rpc = load_stubs(stubs_dir(opt.build))
    from google.protobuf import json_format

    options = [("grpc.max_receive_message_length", -1)]
    if opt.wait > 0:
        # gRPC's reconnect back-off starts at 1 s and grows 1.6x: a daemon that comes up
        # after the first attempt would be seen seconds late. Retry every 0.1-0.5 s instead.
        options += [("grpc.initial_reconnect_backoff_ms", 100),
                    ("grpc.min_reconnect_backoff_ms", 100),
                    ("grpc.max_reconnect_backoff_ms", 500)]
    channel = grpc.insecure_channel(opt.connect, options=options)
    stub = rpc.StevedoreStub(channel)
    if opt.wait > 0:
        try:
            # wait_for_ready: the call waits for the connection instead of failing at once.
            health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest(),
                                                      timeout=opt.wait, wait_for_ready=True)
        except grpc.RpcError as e:
            print("stevedore_client: no answer from %s within --wait %g s (%s)"
                  % (opt.connect, opt.wait, e.code().name), file=sys.stderr)
            return 1
    overrides = []
    for s in opt.set:
        if "=" not in s:
            print("stevedore_client: --set needs STAGE.FIELD=VALUE, got '%s'" % s, file=sys.stderr)
            return 2
        k, v = s.split("=", 1)
        overrides.append(pb.ParameterValue(name=k, value=v))

    def show(msg):
        print(json_format.MessageToJson(msg, preserving_proto_field_name=True))

    try:
        if opt.command == "health":
            r = health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest())
            print(health_pb2.HealthCheckResponse.ServingStatus.Name(r.status))
        elif opt.command == "status":
            show(stub.GetStatus(pb.GetStatusRequest()))
        elif opt.command == "trigger":
            show(stub.Trigger(pb.TriggerRequest(parameter_set=opt.parameter_set, overrides=overrides)))
        elif opt.command == "detect":
            if len(opt.args) != 1:
                print("stevedore_client: detect needs one SCAN.ply", file=sys.stderr)
                return 2
            scan = read_ply(opt.args[0], scan_pb2)
            up = stub.UploadScan(chunks(scan, scan_pb2))
            show(stub.Detect(pb.DetectRequest(scan_id=up.scan_id, parameter_set=opt.parameter_set,
                                              overrides=overrides)))
        elif opt.command == "watch":
            limit = int(opt.args[0]) if opt.args else 0
            for k, r in enumerate(stub.WatchResults(pb.WatchResultsRequest()), 1):
                show(r)
                if limit and k >= limit:
                    break
        elif opt.command == "segmenters":
            show(stub.ListSegmenters(pb.ListSegmentersRequest()))
        elif opt.command == "config":
            print(stub.GetConfig(pb.GetConfigRequest()).yaml, end="")
    except grpc.RpcError as e:
        print("stevedore_client: %s: %s" % (e.code().name, e.details()), file=sys.stderr)
        return 1
    except (OSError, ValueError) as e:
        print("stevedore_client: %s" % e, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
