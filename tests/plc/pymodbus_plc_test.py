#!/usr/bin/python3
"""Debian's pymodbus as the PLC against the real Stevedore Modbus server (tests/plc/plc_test_server
with the fake backend). Independently of the C++ code: decodes the registers by the rules of
docs/plc-register-map.md and compares them with the fake backend's result formula
(tests/support/fake_backend.hpp MakeResult), to the last micrometre and millidegree.

usage: pymodbus_plc_test.py PATH/TO/plc_test_server
"""
import math
import struct
import subprocess
import sys
import time

from pymodbus.client import ModbusTcpClient

VISION = 100
N_VISION = 120
ACK_SEQ, DONE_SEQ, STATE, STATUS_BITS, RESULT_CODE, RESULT_SEQ = 104, 105, 102, 103, 106, 107
OBJECT_COUNT, PAGE_INDEX, OBJECTS_IN_PAGE, OBJECTS_REMAINING, RESULT_ID = 108, 109, 110, 111, 120
FIRST_OBJECT, SLOT = 124, 24
BIT_ACK, BIT_NACK, BIT_BUSY, BIT_RESULT_VALID = 1 << 1, 1 << 2, 1 << 3, 1 << 4

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def round_half_away(x):
    return int(math.floor(abs(x) + 0.5)) * (1 if x >= 0 else -1)


def i32(hi, lo):
    return struct.unpack(">i", struct.pack(">HH", hi, lo))[0]


def expected_objects(k, n):
    """MakeResult(k, n) of fake_backend.hpp as the PLC must see it (zyx_kuka_abc, um, mdeg)."""
    out = []
    for i in range(n):
        u = (k % 1000) * 1e-3 + i * 0.1
        xyz = (1.0 + u + 0.00000037, -0.5 + u * 0.5, 0.25 - u)
        abc = (0.3 + u, -0.2 + 0.1 * u, 0.1 - 0.2 * u)
        slots = [round_half_away(v * 1e6) for v in xyz]
        slots += [round_half_away(math.degrees(a) * 1000) for a in abc] + [0]
        out.append({"rank": i + 1, "pose": slots, "score": round_half_away((0.5 + 0.001 * ((k + i) % 400)) * 1e4),
                    "width_um": round_half_away((0.4 + i * 0.01) * 1e6)})
    return out


class Plc:
    def __init__(self, port, cdab=False):
        self.client = ModbusTcpClient("127.0.0.1", port=port, timeout=3)
        check(self.client.connect(), "connect")
        self.cdab = cdab

    def block(self):
        rr = self.client.read_holding_registers(VISION, N_VISION, slave=1)
        check(not rr.isError(), "read of the vision block: %s" % rr)
        regs = rr.registers
        check(len(regs) == N_VISION, "120 registers in one read")
        return lambda a: regs[a - VISION]

    def u32(self, r, a):
        hi, lo = (r(a + 1), r(a)) if self.cdab else (r(a), r(a + 1))
        return (hi << 16) | lo

    def i32at(self, r, a):
        hi, lo = (r(a + 1), r(a)) if self.cdab else (r(a), r(a + 1))
        return i32(hi, lo)

    def test_pattern(self):
        """Registers 220..223 decoded as a PLC program would, in this client's word order."""
        rr = self.client.read_holding_registers(220, 4, slave=1)
        check(not rr.isError(), "read of the test pattern: %s" % rr)
        regs = rr.registers
        r = lambda a: regs[a - 220]
        f = struct.unpack(">f", struct.pack(">I", self.u32(r, 220)))[0]
        return f, self.i32at(r, 222), regs

    def poll(self, pred, what):
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            r = self.block()
            if pred(r):
                return r
            time.sleep(0.002)  # the PLC's poll cycle
        check(False, "timed out waiting for " + what)
        return self.block()

    def command(self, code, seq, param=0):
        wr = self.client.write_registers(0, [code, seq, param, param, 0], slave=1)
        check(not wr.isError(), "command write: %s" % wr)

    def page(self, r):
        objs = []
        for s in range(r(OBJECTS_IN_PAGE)):
            base = FIRST_OBJECT + s * SLOT
            objs.append({"rank": r(base), "score": r(base + 2),
                         "pose": [self.i32at(r, base + 4 + 2 * j) for j in range(7)],
                         "width_um": self.i32at(r, base + 18)})
        return objs


def start_server(binary, *args):
    proc = subprocess.Popen([binary, "--objects", "6", *args], stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    check(line.startswith("port "), "server prints its port, got %r" % line)
    return proc, int(line.split()[1])


def handshake_and_pages(binary):
    proc, port = start_server(binary)
    try:
        plc = Plc(port)
        r = plc.block()
        check(r(100) == 3, "interface_version 3")
        f, n, regs = plc.test_pattern()
        check(abs(f - 123.456) < 1e-4 and n == 0x01020304, "test pattern %r %r" % (f, n))
        check(regs == [0x42F6, 0xE979, 0x0102, 0x0304], "abcd test pattern on the wire: %s" % regs)
        plc.command(1, 1, 2)  # capture + detect, seq 1, parameter set 2
        r = plc.poll(lambda r: r(ACK_SEQ) == 1, "ack_seq 1")
        check(r(STATUS_BITS) & BIT_ACK and not r(STATUS_BITS) & BIT_NACK, "ack bit")
        r = plc.poll(lambda r: r(DONE_SEQ) == 1, "done_seq 1")
        check(r(STATE) == 3 and r(RESULT_CODE) == 1, "done ok, result ok")
        check(r(STATUS_BITS) & BIT_RESULT_VALID, "result valid")
        check(r(OBJECT_COUNT) == 6 and r(OBJECTS_IN_PAGE) == 4 and r(OBJECTS_REMAINING) == 2,
              "6 objects, 4 in page 0")
        check(plc.u32(r, RESULT_ID) == 1, "result_id 1 (abcd)")
        want = expected_objects(1, 6)
        got = plc.page(r)
        plc.command(4, 2)  # next page
        r = plc.poll(lambda r: r(DONE_SEQ) == 2, "done_seq 2 (next page)")
        check(r(PAGE_INDEX) == 1 and r(OBJECTS_IN_PAGE) == 2 and r(OBJECTS_REMAINING) == 0, "page 1")
        got += plc.page(r)
        check(got == want, "objects equal the backend's to the um / mdeg:\n got  %s\n want %s" % (got, want))

        # Exceptions: write to the read-only block -> 02; read of 126 registers -> 03.
        wr = plc.client.write_register(102, 1, slave=1)
        check(wr.isError() and getattr(wr, "exception_code", None) == 2, "write to ro -> exception 02: %s" % wr)
        rr = plc.client.read_holding_registers(100, 126, slave=1)
        check(rr.isError() and getattr(rr, "exception_code", None) == 3, "read 126 -> exception 03: %s" % rr)
        check(plc.block()(100) == 3, "still serving after the exceptions")

        plc.command(42, 3)  # unknown command
        r = plc.poll(lambda r: r(ACK_SEQ) == 3, "ack_seq 3")
        check(r(STATUS_BITS) & BIT_NACK and r(RESULT_CODE) == 5, "unknown command -> nack, result code 5")

        result_seq = r(RESULT_SEQ)
        wr = plc.client.write_register(6, result_seq, slave=1)  # result_ack_seq
        check(not wr.isError(), "result ack write")
        r = plc.poll(lambda r: not r(STATUS_BITS) & BIT_RESULT_VALID, "result_valid to clear")
        check(r(STATE) == 1, "state ready after the ack")

        # Reconnect after the client drops.
        plc.client.close()
        plc2 = Plc(port)
        check(plc2.block()(DONE_SEQ) == 2, "reconnected client sees done_seq 2")
        plc2.client.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    check(proc.returncode == 0, "server exits cleanly on SIGTERM")


def word_order_cdab(binary):
    proc, port = start_server(binary, "--word-order", "cdab")
    try:
        plc = Plc(port, cdab=True)
        f, n, regs = plc.test_pattern()
        check(abs(f - 123.456) < 1e-4 and n == 0x01020304, "cdab test pattern %r %r" % (f, n))
        check(regs == [0xE979, 0x42F6, 0x0304, 0x0102], "cdab test pattern on the wire: %s" % regs)
        plc.command(1, 1)
        r = plc.poll(lambda r: r(DONE_SEQ) == 1, "done_seq 1 (cdab)")
        check(r(RESULT_ID) == 1 and r(RESULT_ID + 1) == 0, "cdab: low word first on the wire")
        check(plc.page(r) == expected_objects(1, 6)[:4], "cdab poses")
        plc.client.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def main():
    binary = sys.argv[1]
    handshake_and_pages(binary)
    word_order_cdab(binary)
    if failures:
        print("%d check(s) failed" % len(failures))
        return 1
    print("pymodbus PLC test: all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
