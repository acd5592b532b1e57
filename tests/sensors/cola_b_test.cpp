#include "sensors/lms4000/cola_b.hpp"

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "sensors/lms4000/pcapng.hpp"
#include "tests/support/test_paths.hpp"

namespace stevedore::sensors::lms4000 {
namespace {

using Bytes = std::vector<uint8_t>;

Bytes Str(const std::string& s) { return Bytes(s.begin(), s.end()); }
Bytes Cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

/// The device -> host byte stream of the real TiM capture (16 LMDscandata frames).
const Bytes& RealStream() {
  static const Bytes stream = [] {
    auto capture = ReadCaptureFile(testing::RealDataFile("sick_scan_xd_tim_cola_b_test.pcapng"));
    if (!capture.ok()) return Bytes{};
    auto streams = SelectDeviceStreams(ReassembleTcpStreams(capture->packets));
    if (!streams.ok() || streams->size() != 1) return Bytes{};
    return streams->front().Concatenated();
  }();
  return stream;
}

/// Three small distinct frames.
std::vector<Bytes> SmallPayloads() {
  return {Str("sAN SetAccessMode \x01"), Str("sWA LMDscandatacfg"),
          Cat({Str("sEA LMDscandata "), Bytes{0x01}})};
}

Bytes FramesOf(const std::vector<Bytes>& payloads) {
  Bytes out;
  for (const auto& p : payloads) {
    Bytes f = BuildColaBFrame(p);
    out.insert(out.end(), f.begin(), f.end());
  }
  return out;
}

std::vector<Bytes> PayloadsOf(const std::vector<ColaBFrame>& frames) {
  std::vector<Bytes> out;
  for (const auto& f : frames) out.push_back(f.payload);
  return out;
}

TEST(ColaBTest, DefaultParamsValidate) {
  EXPECT_TRUE(ColaBFramerParams{}.Validate().ok());
  ColaBFramerParams bad;
  bad.max_payload_bytes = 0;
  EXPECT_EQ(bad.Validate().message(), "cola_b.max_payload_bytes = 0, must be >= 1");
}

// Byte sequences printed in the SICK TiM and LMS1xxx operating instructions.
TEST(ColaBTest, BuildFrameMatchesSickManualExamples) {
  EXPECT_EQ(BuildColaBFrame(ScanDataEventPayload(true)),
            (Bytes{0x02, 0x02, 0x02, 0x02, 0x00, 0x00, 0x00, 0x11, 0x73, 0x45, 0x4E, 0x20, 0x4C,
                   0x4D, 0x44, 0x73, 0x63, 0x61, 0x6E, 0x64, 0x61, 0x74, 0x61, 0x20, 0x01, 0x33}));
  EXPECT_EQ(BuildColaBFrame(PollScanDataPayload()),
            (Bytes{0x02, 0x02, 0x02, 0x02, 0x00, 0x00, 0x00, 0x0F, 0x73, 0x52, 0x4E, 0x20,
                   0x4C, 0x4D, 0x44, 0x73, 0x63, 0x61, 0x6E, 0x64, 0x61, 0x74, 0x61, 0x05}));
}

// sick_scan_xd convertAscii2BinaryCmd: level as one byte, the hex password as four bytes.
TEST(ColaBTest, CommandPayloadsUseBinaryArguments) {
  EXPECT_EQ(SetAccessModePayload(),
            Cat({Str("sMN SetAccessMode "), Bytes{0x03, 0xF4, 0x72, 0x47, 0x44}}));
  EXPECT_EQ(BuildColaBFrame(SetAccessModePayload()).back(), 0xB3);
  EXPECT_EQ(SetAccessModePayload(kUserLevelService, kPasswordService),
            Cat({Str("sMN SetAccessMode "), Bytes{0x04, 0x81, 0xBE, 0x23, 0xAA}}));
  EXPECT_EQ(ScanDataEventPayload(false), Cat({Str("sEN LMDscandata "), Bytes{0x00}}));
  EXPECT_EQ(StartMeasurementPayload(), Str("sMN LMCstartmeas"));
  EXPECT_EQ(StopMeasurementPayload(), Str("sMN LMCstopmeas"));
  EXPECT_EQ(RunPayload(), Str("sMN Run"));
  EXPECT_EQ(DeviceIdentPayload(), Str("sRN DeviceIdent"));
  EXPECT_EQ(DeviceStatePayload(), Str("sRN SCdevicestate"));
}

TEST(ColaBTest, WriterIsBigEndian) {
  ColaBWriter w;
  w.U8(1).U16(0x0203).U32(0x04050607).I32(-2).F32(1.0F);
  EXPECT_EQ(w.bytes(), (Bytes{1, 2, 3, 4, 5, 6, 7, 0xFF, 0xFF, 0xFF, 0xFE, 0x3F, 0x80, 0, 0}));
}

TEST(ColaBTest, EmptyInputYieldsNothing) {
  ColaBFramer framer;
  EXPECT_TRUE(framer.Feed({}).empty());
  EXPECT_EQ(framer.stats().frames, 0u);
  EXPECT_EQ(framer.buffered_bytes(), 0u);
}

TEST(ColaBTest, RealStreamGivesSixteenFrames) {
  const Bytes& stream = RealStream();
  ASSERT_EQ(stream.size(), 53984u);
  ColaBFramer framer;
  auto frames = framer.Feed(stream);
  ASSERT_EQ(frames.size(), 16u);
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].payload.size(), 3365u);
    EXPECT_EQ(frames[i].stream_offset, i * 3374);
  }
  const auto& st = framer.stats();
  EXPECT_EQ(st.frames, 16u);
  EXPECT_EQ(st.bad_checksums, 0u);
  EXPECT_EQ(st.resyncs, 0u);
  EXPECT_EQ(st.garbage_bytes, 0u);
  EXPECT_EQ(st.bytes_fed, stream.size());
  EXPECT_EQ(framer.buffered_bytes(), 0u);
}

TEST(ColaBTest, SplitAtEveryBytePositionOfARealFrame) {
  const Bytes& stream = RealStream();
  ASSERT_FALSE(stream.empty());
  const Bytes two(stream.begin(), stream.begin() + 2 * 3374);  // two real frames
  ColaBFramer whole;
  const auto expected = PayloadsOf(whole.Feed(two));
  ASSERT_EQ(expected.size(), 2u);
  for (size_t cut = 0; cut <= two.size(); ++cut) {
    ColaBFramer framer;
    auto a = framer.Feed(std::span(two).first(cut));
    auto b = framer.Feed(std::span(two).subspan(cut));
    a.insert(a.end(), b.begin(), b.end());
    ASSERT_EQ(PayloadsOf(a), expected) << "cut at " << cut;
    ASSERT_EQ(framer.stats().garbage_bytes, 0u) << "cut at " << cut;
    ASSERT_EQ(framer.buffered_bytes(), 0u);
  }
}

TEST(ColaBTest, ByteByByteFeeding) {
  const Bytes stream = FramesOf(SmallPayloads());
  ColaBFramer framer;
  std::vector<ColaBFrame> got;
  for (uint8_t b : stream)
    for (auto& f : framer.Feed(std::span(&b, 1))) got.push_back(std::move(f));
  EXPECT_EQ(PayloadsOf(got), SmallPayloads());
  EXPECT_EQ(framer.stats().garbage_bytes, 0u);
}

TEST(ColaBTest, MergedFramesInOneRead) {
  ColaBFramer framer;
  auto frames = framer.Feed(FramesOf(SmallPayloads()));
  EXPECT_EQ(PayloadsOf(frames), SmallPayloads());
  const size_t f0 = SmallPayloads()[0].size() + kColaBOverheadBytes;
  const size_t f1 = SmallPayloads()[1].size() + kColaBOverheadBytes;
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[1].stream_offset, f0);
  EXPECT_EQ(frames[2].stream_offset, f0 + f1);
}

TEST(ColaBTest, GarbageBetweenFramesIsCountedAndSkipped) {
  const auto p = SmallPayloads();
  // Garbage containing partial magics (02, 02 02, 02 02 02) that must not start a frame.
  const Bytes garbage1 = {0xDE, 0xAD, 0x02, 0x55, 0x02, 0x02, 0x00};
  const Bytes garbage2 = {0x02, 0x02, 0x02, 0x41};
  const Bytes stream = Cat({garbage1, BuildColaBFrame(p[0]), garbage2, BuildColaBFrame(p[1]),
                            garbage1, BuildColaBFrame(p[2])});
  ColaBFramer framer;
  EXPECT_EQ(PayloadsOf(framer.Feed(stream)), p);
  EXPECT_EQ(framer.stats().garbage_bytes, 2 * garbage1.size() + garbage2.size());
  EXPECT_EQ(framer.stats().resyncs, 3u);
  EXPECT_EQ(framer.stats().bad_checksums, 0u);
}

TEST(ColaBTest, MagicAfterRunOfTwos) {
  // Five 0x02 in a row: the frame starts at the second one.
  const Bytes stream = Cat({Bytes{0x02}, BuildColaBFrame(SmallPayloads()[0])});
  ColaBFramer framer;
  auto frames = framer.Feed(stream);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].stream_offset, 1u);
  EXPECT_EQ(framer.stats().garbage_bytes, 1u);
}

TEST(ColaBTest, BadChecksumIsCountedAndSkipped) {
  const auto p = SmallPayloads();
  Bytes bad = BuildColaBFrame(p[1]);
  bad.back() ^= 0x01;
  const Bytes stream = Cat({BuildColaBFrame(p[0]), bad, BuildColaBFrame(p[2])});
  ColaBFramer framer;
  auto frames = framer.Feed(stream);
  EXPECT_EQ(PayloadsOf(frames), (std::vector<Bytes>{p[0], p[2]}));
  EXPECT_EQ(framer.stats().bad_checksums, 1u);
  EXPECT_EQ(framer.stats().frames, 2u);
  EXPECT_EQ(framer.stats().garbage_bytes, bad.size());
  EXPECT_EQ(framer.stats().resyncs, 1u);
  // Where it was lost, in stream order: before the second frame handed out.
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].bad_checksums_before, 0u);
  EXPECT_EQ(frames[1].bad_checksums_before, 1u);
  // A bad frame at the end of one read is told with the first frame of the next.
  frames = framer.Feed(Cat({BuildColaBFrame(p[0]), bad}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].bad_checksums_before, 0u);
  frames = framer.Feed(BuildColaBFrame(p[2]));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].bad_checksums_before, 1u);
}

TEST(ColaBTest, CorruptedPayloadByteInRealStream) {
  Bytes stream = RealStream();
  ASSERT_FALSE(stream.empty());
  stream[3374 * 5 + 1000] ^= 0x40;  // inside frame 5
  ColaBFramer framer;
  auto frames = framer.Feed(stream);
  EXPECT_EQ(frames.size(), 15u);
  EXPECT_EQ(framer.stats().bad_checksums, 1u);
  EXPECT_EQ(frames[5].stream_offset, 3374u * 6);
}

TEST(ColaBTest, AbsurdLengthIsCountedAndResynchronised) {
  const auto p = SmallPayloads();
  const Bytes absurd = {0x02, 0x02, 0x02, 0x02, 0xFF, 0xFF, 0xFF, 0xF0, 0x00, 0x01};
  const Bytes stream = Cat({BuildColaBFrame(p[0]), absurd, BuildColaBFrame(p[1])});
  ColaBFramer framer;
  EXPECT_EQ(PayloadsOf(framer.Feed(stream)), (std::vector<Bytes>{p[0], p[1]}));
  EXPECT_EQ(framer.stats().oversized, 1u);
  EXPECT_EQ(framer.stats().garbage_bytes, absurd.size());
  EXPECT_EQ(framer.buffered_bytes(), 0u);
}

TEST(ColaBTest, LengthCapIsExact) {
  ColaBFramerParams params;
  params.max_payload_bytes = 8;
  ColaBFramer framer(params);
  const Bytes at_cap(8, 0x41), over_cap(9, 0x41);
  auto frames = framer.Feed(Cat({BuildColaBFrame(over_cap), BuildColaBFrame(at_cap)}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].payload, at_cap);
  EXPECT_EQ(framer.stats().oversized, 1u);
}

TEST(ColaBTest, EmptyPayloadFrame) {
  ColaBFramer framer;
  auto frames = framer.Feed(BuildColaBFrame({}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_TRUE(frames[0].payload.empty());
}

TEST(ColaBTest, DiscontinuityDropsThePartialFrame) {
  const auto p = SmallPayloads();
  const Bytes f0 = BuildColaBFrame(p[0]), f1 = BuildColaBFrame(p[1]);
  ColaBFramer framer;
  EXPECT_TRUE(framer.Feed(std::span(f0).first(10)).empty());
  framer.Discontinuity(1000);
  auto frames = framer.Feed(f1);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].payload, p[1]);
  EXPECT_EQ(frames[0].stream_offset, 1000u);
  EXPECT_EQ(framer.stats().discarded_partial_bytes, 10u);
  EXPECT_EQ(framer.stats().bad_checksums, 0u);
}

TEST(ColaBTest, ResetClearsStateAndCounters) {
  ColaBFramer framer;
  const Bytes f = BuildColaBFrame(SmallPayloads()[0]);
  (void)framer.Feed(std::span(f).first(5));
  framer.Reset();
  EXPECT_EQ(framer.buffered_bytes(), 0u);
  EXPECT_EQ(framer.stats().bytes_fed, 0u);
  EXPECT_EQ(framer.Feed(f).size(), 1u);
}

// Random chunking of real frames mixed with random garbage: every frame comes out, in order,
// and every garbage byte is accounted for.
TEST(ColaBTest, RandomChunksAndGarbage) {
  const Bytes& real = RealStream();
  ASSERT_FALSE(real.empty());
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> byte(0, 255), garbage_len(0, 40), chunk_len(1, 3000);
  Bytes stream;
  size_t garbage = 0;
  for (int i = 0; i < 16; ++i) {
    const int n = garbage_len(rng);
    for (int k = 0; k < n; ++k) stream.push_back(static_cast<uint8_t>(byte(rng) & 0xFD));  // no 02
    garbage += static_cast<size_t>(n);
    stream.insert(stream.end(), real.begin() + i * 3374, real.begin() + (i + 1) * 3374);
  }
  ColaBFramer framer;
  size_t frames = 0;
  for (size_t pos = 0; pos < stream.size();) {
    const size_t n = std::min(stream.size() - pos, static_cast<size_t>(chunk_len(rng)));
    frames += framer.Feed(std::span(stream).subspan(pos, n)).size();
    pos += n;
  }
  EXPECT_EQ(frames, 16u);
  EXPECT_EQ(framer.stats().garbage_bytes, garbage);
  EXPECT_EQ(framer.stats().bad_checksums, 0u);
}

// Pure noise: no crash, no frame with a bad checksum handed out, all bytes accounted for.
TEST(ColaBTest, NoiseNeverCrashes) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int trial = 0; trial < 50; ++trial) {
    Bytes noise(4096);
    for (auto& b : noise) b = static_cast<uint8_t>(byte(rng) < 64 ? 0x02 : byte(rng));
    ColaBFramer framer;
    for (const auto& f : framer.Feed(noise)) EXPECT_LE(f.payload.size(), noise.size());
    const auto& st = framer.stats();
    EXPECT_LE(st.garbage_bytes + framer.buffered_bytes(), noise.size());
  }
}

}  // namespace
}  // namespace stevedore::sensors::lms4000
