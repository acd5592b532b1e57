#!/usr/bin/python3
"""Measures what idle clients do to stevedored (docs/reliability.md): GetStatus, health and
Trigger latency alone, then with N upload streams that sent only a header (4 M points
announced) and N WatchResults streams that are never read, each on its own connection.

  /usr/bin/python3 tools/idle_clients_probe.py [--connect HOST:PORT] [--build DIR]
                                                [--streams N] [--calls N] [--pid PID]

Prints one JSON object: latencies [ms] (p50, p99, max), failures by status code, how the
streams were answered, and with --pid the daemon's resident and peak memory [MB].
"""
import argparse
import json
import os
import sys
import threading
import time

here = os.path.dirname(os.path.abspath(__file__))


def load_stubs(build):
    sys.path.insert(0, os.path.join(build, "proto", "python"))
    import grpc
    grpc.__path__.append(os.path.join(build, "proto", "python", "grpc"))
    from grpc.health.v1 import health_pb2, health_pb2_grpc
    from stevedore.v1 import scan_pb2, service_pb2, service_pb2_grpc
    return grpc, health_pb2, health_pb2_grpc, scan_pb2, service_pb2, service_pb2_grpc


def memory_mb(pid):
    out = {}
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                out[key] = round(int(value.split()[0]) / 1024.0, 1)
    return out


def percentiles(ms):
    if not ms:
        return {}
    ms = sorted(ms)
    return {"p50": round(ms[len(ms) // 2], 2), "p99": round(ms[min(len(ms) - 1, int(len(ms) * 0.99))], 2),
            "max": round(ms[-1], 2), "n": len(ms)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", default="127.0.0.1:50051")
    ap.add_argument("--build", default=os.path.join(here, "..", "build"))
    ap.add_argument("--streams", type=int, default=100)
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--pid", type=int, default=0)
    opt = ap.parse_args()
    grpc, health_pb2, health_pb2_grpc, scan_pb2, pb, rpc = load_stubs(opt.build)

    def channel():
        return grpc.insecure_channel(opt.connect, options=[("grpc.use_local_subchannel_pool", 1)])

    main_channel = channel()
    stub = rpc.StevedoreStub(main_channel)
    health = health_pb2_grpc.HealthStub(main_channel)

    def measure():
        status_ms, health_ms, failures = [], [], {}
        for _ in range(opt.calls):
            for call, out in ((lambda: stub.GetStatus(pb.GetStatusRequest(), timeout=10), status_ms),
                              (lambda: health.Check(health_pb2.HealthCheckRequest(
                                  service="stevedore.v1.Stevedore"), timeout=10), health_ms)):
                t = time.perf_counter()
                try:
                    call()
                    out.append(1e3 * (time.perf_counter() - t))
                except grpc.RpcError as e:
                    failures[e.code().name] = failures.get(e.code().name, 0) + 1
        trigger = {}
        t = time.perf_counter()
        try:
            r = stub.Trigger(pb.TriggerRequest(), timeout=60)
            trigger = {"ms": round(1e3 * (time.perf_counter() - t), 1), "boxes": len(r.boxes)}
        except grpc.RpcError as e:
            trigger = {"error": e.code().name, "message": e.details()}
        out = {"GetStatus_ms": percentiles(status_ms), "health_ms": percentiles(health_ms),
               "failures": failures, "Trigger": trigger}
        if opt.pid:
            out["memory_mb"] = memory_mb(opt.pid)
        return out

    report = {"streams_each": opt.streams, "alone": measure()}

    release = threading.Event()

    def header_then_silence():
        c = scan_pb2.ScanChunk()
        h = c.header
        h.rows, h.cols = 2000, 2000
        h.has_intensity = h.has_rgb = h.has_label = h.has_status = True
        yield c
        release.wait()

    channels, uploads, watches = [], [], []
    for _ in range(opt.streams):
        ch = channel()
        channels.append(ch)
        s = rpc.StevedoreStub(ch)
        uploads.append(s.UploadScan.future(header_then_silence(), timeout=120))
        watches.append(s.WatchResults(pb.WatchResultsRequest(), timeout=120))
    time.sleep(1.0)  # let every stream reach the server before measuring
    report["with_idle_streams"] = measure()

    def answered(calls):
        codes = {}
        for c in calls:
            if c.done():
                name = c.code().name
                codes[name] = codes.get(name, 0) + 1
            else:
                codes["open"] = codes.get("open", 0) + 1
        return codes

    report["uploads"] = answered(uploads)
    report["watches"] = answered(watches)
    release.set()
    for c in uploads + watches:
        c.cancel()
    for ch in channels:
        ch.close()
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
