#include "sensors/lms4000/decode.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <tuple>

namespace stevedore::sensors::lms4000 {
namespace {

std::string Printable(const std::string& s) {
  std::string out;
  for (char c : s) {
    const auto b = static_cast<uint8_t>(c);
    if (b >= 0x20 && b < 0x7F) {
      out += c;
    } else {
      char buf[5];
      std::snprintf(buf, sizeof(buf), "\\x%02x", b);
      out += buf;
    }
  }
  return out;
}

std::string Hex(const std::vector<uint8_t>& bytes) {
  std::string out;
  out.reserve(bytes.size() * 2);
  for (uint8_t b : bytes) {
    char buf[3];
    std::snprintf(buf, sizeof(buf), "%02x", b);
    out += buf;
  }
  return out;
}

/// Shortest decimal that reads back as the same float ("0.1", not "0.100000001").
std::string Shortest(float v) {
  char buf[32];
  auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  return ec == std::errc() ? std::string(buf, end) : std::string("nan");
}
/// The float as the double its shortest decimal denotes, for JSON.
double JsonFloat(float v) { return std::strtod(Shortest(v).c_str(), nullptr); }

template <typename T>
std::pair<T, T> MinMax(const std::vector<T>& data) {
  auto [lo, hi] = std::minmax_element(data.begin(), data.end());
  return {*lo, *hi};
}

template <typename T>
void AppendChannel(std::string& line, const LmdChannel<T>& ch, int bits) {
  line += " | " + Printable(ch.name) + (bits == 8 ? " (8-bit)" : "") + " scale " +
          Shortest(ch.scale) + " offset " + Shortest(ch.offset) + " start " +
          std::to_string(ch.start_angle) + " step " + std::to_string(ch.angular_step) + " count " +
          std::to_string(ch.data.size());
  if (ch.data.empty()) {
    line += " min - max -";
  } else {
    auto [lo, hi] = MinMax(ch.data);
    line += " min " + std::to_string(lo) + " max " + std::to_string(hi);
  }
}

template <typename T>
nlohmann::ordered_json ChannelJson(const LmdChannel<T>& ch, int bits) {
  nlohmann::ordered_json j = {{"name", Printable(ch.name)},    {"bits", bits},
                              {"scale", JsonFloat(ch.scale)},  {"offset", JsonFloat(ch.offset)},
                              {"start_angle", ch.start_angle}, {"angular_step", ch.angular_step},
                              {"count", ch.data.size()}};
  if (ch.data.empty()) {
    j["min"] = nullptr;
    j["max"] = nullptr;
  } else {
    auto [lo, hi] = MinMax(ch.data);
    j["min"] = lo;
    j["max"] = hi;
  }
  return j;
}

nlohmann::ordered_json ScanJson(const LmdScanData& s) {
  nlohmann::ordered_json j = {
      {"command_type", s.command_type},
      {"version", s.version},
      {"device_number", s.device_number},
      {"serial_number", s.serial_number},
      {"device_status", {s.device_status[0], s.device_status[1]}},
      {"telegram_counter", s.telegram_counter},
      {"scan_counter", s.scan_counter},
      {"time_since_startup_us", s.time_since_startup_us},
      {"time_of_transmission_us", s.time_of_transmission_us},
      {"inputs_status", {s.inputs_status[0], s.inputs_status[1]}},
      {"outputs_status", {s.outputs_status[0], s.outputs_status[1]}},
      {"layer_angle", s.layer_angle},
      {"scan_frequency", s.scan_frequency},
      {"scan_frequency_hz", s.ScanFrequencyHz()},
      {"measurement_frequency", s.measurement_frequency},
  };
  j["encoders"] = nlohmann::ordered_json::array();
  for (const auto& e : s.encoders)
    j["encoders"].push_back({{"position_ticks", e.position_ticks}, {"speed", e.speed}});
  j["channels"] = nlohmann::ordered_json::array();
  for (const auto& ch : s.channels16) j["channels"].push_back(ChannelJson(ch, 16));
  for (const auto& ch : s.channels8) j["channels"].push_back(ChannelJson(ch, 8));
  if (s.position) {
    const auto& p = *s.position;
    j["position"] = {{"x", JsonFloat(p.x)},
                     {"y", JsonFloat(p.y)},
                     {"z", JsonFloat(p.z)},
                     {"rot_x", JsonFloat(p.rot_x)},
                     {"rot_y", JsonFloat(p.rot_y)},
                     {"rot_z", JsonFloat(p.rot_z)},
                     {"rotation_type", p.rotation_type},
                     {"transmits_name", p.transmits_name}};
  } else {
    j["position"] = nullptr;
  }
  j["device_name"] = s.device_name ? nlohmann::ordered_json(Printable(*s.device_name)) : nullptr;
  j["comment"] = s.comment ? nlohmann::ordered_json(Printable(*s.comment)) : nullptr;
  if (s.time) {
    const auto& t = *s.time;
    j["time"] = {{"year", t.year},
                 {"month", t.month},
                 {"day", t.day},
                 {"hour", t.hour},
                 {"minute", t.minute},
                 {"second", t.second},
                 {"microsecond", t.microsecond}};
  } else {
    j["time"] = nullptr;
  }
  if (s.event) {
    j["event"] = {{"type", Printable(s.event->type)},
                  {"encoder_ticks", s.event->encoder_ticks},
                  {"time_us", s.event->time_us},
                  {"angle", s.event->angle}};
  } else {
    j["event"] = nullptr;
  }
  return j;
}

std::string ReplyLine(const Reply& r) {
  std::string line = "reply " + Printable(r.command_type);
  if (r.kind == ReplyKind::kError) {
    line += " error " + std::to_string(r.error_code) + " " + r.error_name;
  } else {
    if (!r.name.empty()) line += " " + Printable(r.name);
    if (!r.arguments.empty()) line += " args " + Hex(r.arguments);
  }
  return line;
}

std::string StreamLine(const DecodedStreamInfo& s) {
  return "stream " + s.name + ": " + std::to_string(s.segments) + " segments, " +
         std::to_string(s.bytes) + " bytes, " + std::to_string(s.gap_bytes) + " gap bytes, " +
         std::to_string(s.duplicate_bytes) + " duplicate bytes, " +
         std::to_string(s.unfinished_bytes) + " unfinished bytes";
}

std::string At(const FrameLocation& at) {
  return "[stream " + std::to_string(at.stream_index) + " offset " +
         std::to_string(at.stream_offset) + "] ";
}

}  // namespace

DecodeResult DecodeStreams(const std::vector<TcpStream>& streams, const DecodeParams& params) {
  DecodeResult result;
  auto& sum = result.summary;
  for (size_t si = 0; si < streams.size(); ++si) {
    const TcpStream& stream = streams[si];
    DecodedStreamInfo info;
    info.name = stream.Name();
    info.segments = stream.segments;
    info.bytes = stream.bytes;
    info.gap_bytes = stream.gap_bytes;
    info.duplicate_bytes = stream.duplicate_bytes;

    ColaBFramer framer(params.framer);
    uint64_t next_offset = 0;
    for (const TcpChunk& chunk : stream.chunks) {
      if (chunk.stream_offset != next_offset) framer.Discontinuity(chunk.stream_offset);
      next_offset = chunk.stream_offset + chunk.bytes.size();
      for (ColaBFrame& frame : framer.Feed(chunk.bytes)) {
        const FrameLocation at{si, frame.stream_offset};
        auto reply = ParseReply(frame.payload);
        if (!reply.ok()) {
          result.errors.push_back({at, reply.status().message()});
          ++sum.parse_errors;
        } else if (reply->kind == ReplyKind::kScanData) {
          result.telegrams.push_back({at, std::move(*reply->scan)});
          ++sum.telegrams;
        } else {
          result.replies.push_back({at, std::move(reply).value()});
          ++sum.replies;
        }
      }
    }
    info.unfinished_bytes = framer.buffered_bytes();
    const ColaBFramerStats& fs = framer.stats();
    sum.framer.frames += fs.frames;
    sum.framer.bad_checksums += fs.bad_checksums;
    sum.framer.oversized += fs.oversized;
    sum.framer.resyncs += fs.resyncs;
    sum.framer.garbage_bytes += fs.garbage_bytes;
    sum.framer.discarded_partial_bytes += fs.discarded_partial_bytes;
    sum.framer.bytes_fed += fs.bytes_fed;
    sum.streams.push_back(std::move(info));
  }
  return result;
}

Expected<DecodeResult> DecodeCaptureFile(const std::string& capture_path,
                                         const DecodeParams& params) {
  if (Status st = params.Validate(); !st.ok()) return st;
  auto capture = ReadCaptureFile(capture_path);
  if (!capture.ok()) return capture.status();
  auto streams = SelectDeviceStreams(ReassembleTcpStreams(capture->packets), params.stream);
  if (!streams.ok())
    return Status(streams.status().code(), capture_path + ": " + streams.status().message());
  DecodeResult result = DecodeStreams(*streams, params);
  result.summary.capture = capture_path;
  result.summary.packets = capture->packets.size();
  result.summary.capture_truncated = capture->truncated;
  return result;
}

std::string FormatTelegramLine(const LmdScanData& s) {
  char freq[32];
  std::snprintf(freq, sizeof(freq), "%.2f", s.ScanFrequencyHz());
  std::string line = "telegram " + std::to_string(s.telegram_counter) + " scan " +
                     std::to_string(s.scan_counter) + " time_us " +
                     std::to_string(s.time_since_startup_us) + " freq_hz " + freq + " encoders " +
                     std::to_string(s.encoders.size());
  for (const auto& e : s.encoders)
    line += " [pos " + std::to_string(e.position_ticks) + " speed " + std::to_string(e.speed) + "]";
  for (const auto& ch : s.channels16) AppendChannel(line, ch, 16);
  for (const auto& ch : s.channels8) AppendChannel(line, ch, 8);
  return line;
}

std::string FormatDecodeText(const DecodeResult& r) {
  // Merge telegrams, replies and errors in stream order.
  enum Kind { kTelegram, kReply, kError };
  std::vector<std::tuple<size_t, uint64_t, Kind, size_t>> order;
  for (size_t i = 0; i < r.telegrams.size(); ++i)
    order.emplace_back(r.telegrams[i].at.stream_index, r.telegrams[i].at.stream_offset, kTelegram,
                       i);
  for (size_t i = 0; i < r.replies.size(); ++i)
    order.emplace_back(r.replies[i].at.stream_index, r.replies[i].at.stream_offset, kReply, i);
  for (size_t i = 0; i < r.errors.size(); ++i)
    order.emplace_back(r.errors[i].at.stream_index, r.errors[i].at.stream_offset, kError, i);
  std::sort(order.begin(), order.end());

  std::string out;
  for (const auto& [stream, offset, kind, i] : order) {
    switch (kind) {
      case kTelegram:
        out += FormatTelegramLine(r.telegrams[i].scan);
        break;
      case kReply:
        out += ReplyLine(r.replies[i].reply);
        break;
      case kError:
        out += "error " + At(r.errors[i].at) + r.errors[i].message;
        break;
    }
    out += '\n';
  }
  const auto& s = r.summary;
  for (const auto& st : s.streams) out += StreamLine(st) + '\n';
  out += "framer: " + std::to_string(s.framer.frames) + " frames, " +
         std::to_string(s.framer.garbage_bytes) + " garbage bytes, " +
         std::to_string(s.framer.resyncs) + " resyncs, " + std::to_string(s.framer.oversized) +
         " oversized, " + std::to_string(s.replies) + " other replies, " +
         std::to_string(s.parse_errors) + " parse errors" +
         (s.capture_truncated ? ", capture file truncated" : "") + '\n';
  out += std::to_string(s.telegrams) + " telegrams, " + std::to_string(s.framer.bad_checksums) +
         " bad checksums\n";
  return out;
}

std::string FormatDecodeJson(const DecodeResult& r) {
  nlohmann::ordered_json j;
  j["capture"] = r.summary.capture;
  j["streams"] = nlohmann::ordered_json::array();
  for (const auto& s : r.summary.streams)
    j["streams"].push_back({{"name", s.name},
                            {"segments", s.segments},
                            {"bytes", s.bytes},
                            {"gap_bytes", s.gap_bytes},
                            {"duplicate_bytes", s.duplicate_bytes},
                            {"unfinished_bytes", s.unfinished_bytes}});
  j["telegrams"] = nlohmann::ordered_json::array();
  for (const auto& t : r.telegrams) {
    nlohmann::ordered_json tj = ScanJson(t.scan);
    tj["stream"] = t.at.stream_index;
    tj["stream_offset"] = t.at.stream_offset;
    j["telegrams"].push_back(std::move(tj));
  }
  j["replies"] = nlohmann::ordered_json::array();
  for (const auto& d : r.replies) {
    nlohmann::ordered_json rj = {
        {"stream", d.at.stream_index},         {"stream_offset", d.at.stream_offset},
        {"kind", ReplyKindName(d.reply.kind)}, {"command_type", Printable(d.reply.command_type)},
        {"name", Printable(d.reply.name)},     {"arguments", Hex(d.reply.arguments)}};
    if (d.reply.kind == ReplyKind::kError) {
      rj["error_code"] = d.reply.error_code;
      rj["error_name"] = d.reply.error_name;
    }
    j["replies"].push_back(std::move(rj));
  }
  j["errors"] = nlohmann::ordered_json::array();
  for (const auto& e : r.errors)
    j["errors"].push_back({{"stream", e.at.stream_index},
                           {"stream_offset", e.at.stream_offset},
                           {"message", Printable(e.message)}});
  const auto& s = r.summary;
  j["summary"] = {{"packets", s.packets},
                  {"capture_truncated", s.capture_truncated},
                  {"telegrams", s.telegrams},
                  {"bad_checksums", s.framer.bad_checksums},
                  {"frames", s.framer.frames},
                  {"oversized", s.framer.oversized},
                  {"resyncs", s.framer.resyncs},
                  {"garbage_bytes", s.framer.garbage_bytes},
                  {"discarded_partial_bytes", s.framer.discarded_partial_bytes},
                  {"replies", s.replies},
                  {"parse_errors", s.parse_errors}};
  // Every string above is ASCII; `replace` only guards against a bug throwing from dump().
  return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + '\n';
}

}  // namespace stevedore::sensors::lms4000
