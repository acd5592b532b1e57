#!/usr/bin/python3
"""stevedored driven by a Python client (Debian's python3-grpcio, stubs generated in the build).

Run by ctest:  /usr/bin/python3 tests/service/python_client_test.py BUILD_DIR
It starts the real stevedored on a loopback port, simulates a scan with `stevedore simulate`,
and checks health, reflection, inline and chunked detection (same result), WatchResults with
triggers from another client, the segmenters and a bad request; and that
tools/stevedore_client.py --wait waits for a daemon started after it.
"""
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import unittest

BUILD = os.path.abspath(sys.argv.pop(1) if len(sys.argv) > 1 else "build")
sys.path.insert(0, os.path.join(BUILD, "proto", "python"))
import grpc  # noqa: E402

# Our vendored grpc/health/v1 stubs live beside the Stevedore ones; let the real grpc package
# find them as its subpackage.
grpc.__path__.append(os.path.join(BUILD, "proto", "python", "grpc"))
from grpc.health.v1 import health_pb2, health_pb2_grpc  # noqa: E402
from stevedore.v1 import scan_pb2, service_pb2, service_pb2_grpc  # noqa: E402


def read_sim_ply(path):
    """The organised binary PLY `stevedore simulate` writes: x y z intensity row col."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    rows = cols = n = 0
    for line in header:
        if line.startswith("comment stevedore_grid"):
            rows, cols = map(int, line.split()[2:4])
        if line.startswith("element vertex"):
            n = int(line.split()[2])
    props = [l.split()[2] for l in header if l.startswith("property")][:6]
    assert props == ["x", "y", "z", "intensity", "row", "col"], props
    xyz = [math.nan] * (3 * rows * cols)
    intensity = [0.0] * (rows * cols)
    for x, y, z, i, r, c in struct.iter_unpack("<ffffii", data[end:end + 24 * n]):
        k = r * cols + c
        xyz[3 * k:3 * k + 3] = (x, y, z)
        intensity[k] = i
    return scan_pb2.Scan(frame_id="sensor", rows=rows, cols=cols, xyz_m=xyz, intensity=intensity)


def chunks(scan, per_chunk=40000):
    n = scan.rows * scan.cols
    for first in range(0, n, per_chunk):
        count = min(per_chunk, n - first)
        c = scan_pb2.ScanChunk(first_point=first,
                               xyz_m=scan.xyz_m[3 * first:3 * (first + count)],
                               intensity=scan.intensity[first:first + count])
        if first == 0:
            c.header.frame_id = scan.frame_id
            c.header.rows = scan.rows
            c.header.cols = scan.cols
            c.header.has_intensity = True
        yield c


def comparable(result):
    r = type(result)()
    r.CopyFrom(result)
    for field in ("result_id", "sequence", "source", "finished_unix_us", "timing_ms"):
        r.ClearField(field)
    return r.SerializeToString()


class StevedoredFromPython(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        ready = os.path.join(cls.tmp.name, "port")
        cls.log = open(os.path.join(cls.tmp.name, "log"), "w+")
        cls.proc = subprocess.Popen(
            [os.path.join(BUILD, "apps", "stevedored", "stevedored"), "--listen", "127.0.0.1:0",
             "--ready-file", ready, "--source", "simulator:standard"],
            stdout=cls.log, stderr=cls.log)
        deadline = time.time() + 60
        while not os.path.exists(ready):
            if cls.proc.poll() is not None or time.time() > deadline:
                raise RuntimeError("stevedored did not start")
            time.sleep(0.02)
        with open(ready) as f:
            cls.address = "127.0.0.1:" + f.read().strip()
        options = [("grpc.max_receive_message_length", -1),
                   ("grpc.max_send_message_length", 64 << 20)]
        cls.channel = grpc.insecure_channel(cls.address, options=options)
        cls.stub = service_pb2_grpc.StevedoreStub(cls.channel)
        sim_dir = os.path.join(cls.tmp.name, "sim")
        subprocess.run([os.path.join(BUILD, "apps", "stevedore", "stevedore"), "simulate",
                        "--profiles", "300", "--seed", "5", "--out", sim_dir],
                       check=True, stdout=subprocess.DEVNULL)
        cls.scan = read_sim_ply(os.path.join(sim_dir, "scan.ply"))

    @classmethod
    def tearDownClass(cls):
        cls.channel.close()
        cls.proc.send_signal(signal.SIGTERM)
        code = cls.proc.wait(timeout=30)
        cls.log.seek(0)
        log = cls.log.read()
        cls.log.close()
        cls.tmp.cleanup()
        assert code == 0, "stevedored exited with %d:\n%s" % (code, log)

    def test_health_serving(self):
        health = health_pb2_grpc.HealthStub(self.channel)
        resp = health.Check(health_pb2.HealthCheckRequest(service="stevedore.v1.Stevedore"))
        self.assertEqual(resp.status, health_pb2.HealthCheckResponse.SERVING)

    def test_reflection_lists_the_service(self):
        # ServerReflectionRequest{list_services: ""} is field 7, an empty string: 0x3a 0x00.
        call = self.channel.stream_stream(
            "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
            request_serializer=lambda b: b, response_deserializer=lambda b: b)
        replies = list(call(iter([b"\x3a\x00"])))
        self.assertEqual(len(replies), 1)
        self.assertIn(b"stevedore.v1.Stevedore", replies[0])
        self.assertIn(b"grpc.health.v1.Health", replies[0])

    def test_inline_and_chunked_upload_agree(self):
        inline = self.stub.Detect(service_pb2.DetectRequest(scan=self.scan))
        self.assertEqual(inline.status_code, "OK")
        self.assertGreater(len(inline.boxes), 10)
        up = self.stub.UploadScan(chunks(self.scan))
        self.assertEqual(up.num_points, self.scan.rows * self.scan.cols)
        uploaded = self.stub.Detect(service_pb2.DetectRequest(scan_id=up.scan_id))
        self.assertEqual(comparable(inline), comparable(uploaded))
        box = inline.boxes[0]
        q = box.pose_sensor.orientation
        self.assertAlmostEqual(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z, 1.0, places=9)
        self.assertIn("total", [t.stage for t in inline.timing_ms])

    def test_watch_receives_triggers_from_another_client(self):
        watch = self.stub.WatchResults(service_pb2.WatchResultsRequest())
        received = []

        def read():
            for r in watch:
                received.append(r.result_id)
                if len(received) == 2:
                    return

        reader = threading.Thread(target=read)
        reader.start()
        for _ in range(500):  # the subscription is registered once the server counts it
            if self.stub.GetStatus(service_pb2.GetStatusRequest()).subscribers >= 1:
                break
            time.sleep(0.01)
        other = grpc.insecure_channel(self.address)
        stub2 = service_pb2_grpc.StevedoreStub(other)
        ids = [stub2.Trigger(service_pb2.TriggerRequest()).result_id for _ in range(2)]
        reader.join(timeout=60)
        watch.cancel()
        other.close()
        self.assertEqual(received, ids)

    def test_segmenters(self):
        listed = self.stub.ListSegmenters(service_pb2.ListSegmentersRequest()).segmenters
        names = [s.name for s in listed]
        self.assertIn("ransac", names)
        self.assertIn("region_growing", names)
        up = self.stub.UploadScan(chunks(self.scan))
        resp = self.stub.Segment(service_pb2.SegmentRequest(method="ransac", scan_id=up.scan_id))
        self.assertGreater(len(resp.segments), 0)

    def test_bad_request_names_the_field(self):
        bad = scan_pb2.Scan()
        bad.CopyFrom(self.scan)
        del bad.xyz_m[-1]
        with self.assertRaises(grpc.RpcError) as err:
            self.stub.Detect(service_pb2.DetectRequest(scan=bad))
        self.assertEqual(err.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("scan.xyz_m", err.exception.details())
        # still serving
        health = health_pb2_grpc.HealthStub(self.channel)
        self.assertEqual(health.Check(health_pb2.HealthCheckRequest()).status,
                         health_pb2.HealthCheckResponse.SERVING)


class ClientWaitsForTheDaemon(unittest.TestCase):
    CLIENT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools",
                          "stevedore_client.py")

    def client(self, address, *args):
        return subprocess.Popen([sys.executable, self.CLIENT, "--build", BUILD, "--connect",
                                 address] + list(args),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def test_wait_outlasts_a_late_daemon(self):
        with socket.socket() as s:  # a free port for the daemon to come up on later
            s.bind(("127.0.0.1", 0))
            address = "127.0.0.1:%d" % s.getsockname()[1]
        client = self.client(address, "--wait", "60", "health")
        # The delay is the point of the test: the client starts first and must still be
        # waiting when the daemon is started.
        time.sleep(0.5)
        self.assertIsNone(client.poll(), "the client gave up before the daemon started")
        with tempfile.TemporaryDirectory() as tmp, open(os.path.join(tmp, "log"), "w+") as log:
            daemon = subprocess.Popen(
                [os.path.join(BUILD, "apps", "stevedored", "stevedored"), "--listen", address,
                 "--source", "simulator:standard"], stdout=log, stderr=log)
            try:
                out, err = client.communicate(timeout=60)
            finally:
                daemon.send_signal(signal.SIGTERM)
                daemon.wait(timeout=30)
        self.assertEqual(client.returncode, 0, err)
        self.assertEqual(out, "SERVING\n")

    def test_wait_gives_up_with_one_line(self):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            address = "127.0.0.1:%d" % s.getsockname()[1]
        out, err = self.client(address, "--wait", "0.5", "health").communicate(timeout=60)
        self.assertEqual(out, "")
        self.assertEqual(err, "stevedore_client: no answer from %s within --wait 0.5 s "
                              "(DEADLINE_EXCEEDED)\n" % address)


if __name__ == "__main__":
    unittest.main(verbosity=2)
