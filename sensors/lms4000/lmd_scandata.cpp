#include "sensors/lms4000/lmd_scandata.hpp"

#include <bit>
#include <cassert>
#include <cctype>
#include <limits>
#include <string_view>

#include "sensors/lms4000/cola_b.hpp"

// Notes on the layout (see the header for the table):
//  * measurement_frequency is kept raw. SICK documents it in units of 100 Hz and the TiM
//    capture agrees (162 = 16.2 kHz = 15 Hz x 1080 shots/turn); sick_scan_xd divides values
//    > 10000 by 100 to work around a firmware that sent it in Hz.
//  * Channels are parsed whatever their name; sick_scan_xd stops at the first channel whose
//    name is not DIST*, RSSI*, VANG* or ANGL*.
//  * The blocks after the channels (position, name, comment, time, event) are not read by
//    sick_scan_xd's LMDscandata parser at all; their layout is from the LMS4000/LMS5xx
//    operating instructions and sick_scan_xd's LMDradardata splitter. That splitter reads a
//    fixed 16 characters after the name/comment length byte; we read `length` characters, as
//    the LMS5xx manual ("flexible range from 0 to 16 characters") describes. No capture with a
//    name or comment was available to decide this.

namespace stevedore::sensors::lms4000 {
namespace {

constexpr std::string_view kScanDataName = "LMDscandata";

std::string Printable(std::span<const uint8_t> bytes) {
  std::string out;
  for (uint8_t b : bytes) {
    if (b >= 0x20 && b < 0x7F) {
      out += static_cast<char>(b);
    } else {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[b >> 4];
      out += kHex[b & 0xF];
    }
  }
  return out;
}

/// Bounds-checked big-endian reader with a sticky first error: after a failed read every
/// further read returns 0 and the message of the first failure is kept.
class Reader {
 public:
  explicit Reader(std::span<const uint8_t> data, size_t pos = 0) : data_(data), pos_(pos) {}

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  size_t pos() const { return pos_; }
  size_t remaining() const { return data_.size() - pos_; }
  void Fail(std::string message) {
    if (ok()) error_ = "LMDscandata: " + std::move(message);
  }

  bool Need(size_t n, std::string_view what) {
    if (!ok()) return false;
    if (remaining() >= n) return true;
    Fail(std::string(what) + " needs " + std::to_string(n) + " byte" + (n == 1 ? "" : "s") +
         " at offset " + std::to_string(pos_) + ", payload ends after " +
         std::to_string(data_.size()));
    return false;
  }
  uint8_t U8(std::string_view what) {
    if (!Need(1, what)) return 0;
    return data_[pos_++];
  }
  uint16_t U16(std::string_view what) {
    if (!Need(2, what)) return 0;
    const uint16_t v = static_cast<uint16_t>((data_[pos_] << 8) | data_[pos_ + 1]);
    pos_ += 2;
    return v;
  }
  uint32_t U32(std::string_view what) {
    if (!Need(4, what)) return 0;
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | data_[pos_ + i];
    pos_ += 4;
    return v;
  }
  int32_t I32(std::string_view what) { return static_cast<int32_t>(U32(what)); }
  float F32(std::string_view what) { return std::bit_cast<float>(U32(what)); }
  std::string Chars(size_t n, std::string_view what) {
    if (!Need(n, what)) return {};
    std::string s(reinterpret_cast<const char*>(data_.data() + pos_), n);
    pos_ += n;
    return s;
  }
  /// A 0/1 presence flag (u16); any other value is an error.
  bool Flag(std::string_view what) {
    const uint16_t v = U16(what);
    if (ok() && v > 1)
      Fail(std::string(what) + " = " + std::to_string(v) + " at offset " +
           std::to_string(pos_ - 2) + ", must be 0 or 1");
    return v == 1;
  }

  template <typename T>
  void Channel(LmdChannel<T>& ch, const std::string& label) {
    ch.name = Chars(5, label + " name");
    const std::string named =
        label + " '" +
        Printable({reinterpret_cast<const uint8_t*>(ch.name.data()), ch.name.size()}) + "'";
    ch.scale = F32(named + " scale factor");
    ch.offset = F32(named + " scale offset");
    ch.start_angle = I32(named + " start angle");
    ch.angular_step = U16(named + " angular step");
    const uint16_t count = U16(named + " number of data");
    if (!ok()) return;
    if (remaining() < size_t{count} * sizeof(T)) {
      Fail(named + " declares " + std::to_string(count) + " values, payload ends after " +
           std::to_string(remaining() / sizeof(T)));
      return;
    }
    ch.data.resize(count);
    for (auto& v : ch.data) {
      if constexpr (sizeof(T) == 1)
        v = data_[pos_++];
      else
        v = U16("");
    }
  }

 private:
  std::span<const uint8_t> data_;
  size_t pos_ = 0;
  std::string error_;
};

bool StartsWith(std::span<const uint8_t> payload, std::string_view prefix) {
  return payload.size() >= prefix.size() &&
         std::equal(prefix.begin(), prefix.end(), payload.begin(),
                    [](char c, uint8_t b) { return static_cast<uint8_t>(c) == b; });
}

template <typename T>
Status ValidateChannel(const LmdChannel<T>& ch, const std::string& label) {
  if (ch.name.size() != 5)
    return InvalidArgument(label + " name '" + ch.name + "' has " + std::to_string(ch.name.size()) +
                           " characters, must have 5");
  if (ch.data.size() > std::numeric_limits<uint16_t>::max())
    return InvalidArgument(label + " '" + ch.name + "' has " + std::to_string(ch.data.size()) +
                           " values, at most 65535 fit the count field");
  return {};
}

template <typename T>
void WriteChannel(ColaBWriter& w, const LmdChannel<T>& ch) {
  w.Ascii(ch.name).F32(ch.scale).F32(ch.offset).I32(ch.start_angle).U16(ch.angular_step);
  w.U16(static_cast<uint16_t>(ch.data.size()));
  for (T v : ch.data) {
    if constexpr (sizeof(T) == 1)
      w.U8(v);
    else
      w.U16(v);
  }
}

}  // namespace

const LmdChannel16* LmdScanData::FindChannel16(const std::string& prefix) const {
  for (const auto& ch : channels16)
    if (ch.name.rfind(prefix, 0) == 0) return &ch;
  return nullptr;
}

const LmdChannel8* LmdScanData::FindChannel8(const std::string& prefix) const {
  for (const auto& ch : channels8)
    if (ch.name.rfind(prefix, 0) == 0) return &ch;
  return nullptr;
}

Expected<LmdScanData> ParseLmdScanData(std::span<const uint8_t> payload) {
  LmdScanData s;
  if (StartsWith(payload, "sSN LMDscandata ")) {
    s.command_type = "sSN";
  } else if (StartsWith(payload, "sRA LMDscandata ")) {
    s.command_type = "sRA";
  } else {
    return DataLoss("LMDscandata: payload starts with '" +
                    Printable(payload.first(std::min<size_t>(payload.size(), 16))) +
                    "', expected 'sSN LMDscandata ' or 'sRA LMDscandata '");
  }
  Reader r(payload, 4 + kScanDataName.size() + 1);

  s.version = r.U16("version");
  s.device_number = r.U16("device number");
  s.serial_number = r.U32("serial number");
  s.device_status[0] = r.U8("device status");
  s.device_status[1] = r.U8("device status");
  s.telegram_counter = r.U16("telegram counter");
  s.scan_counter = r.U16("scan counter");
  s.time_since_startup_us = r.U32("time since start-up");
  s.time_of_transmission_us = r.U32("time of transmission");
  s.inputs_status[0] = r.U8("inputs status");
  s.inputs_status[1] = r.U8("inputs status");
  s.outputs_status[0] = r.U8("outputs status");
  s.outputs_status[1] = r.U8("outputs status");
  s.layer_angle = r.U16("layer angle");
  s.scan_frequency = r.U32("scan frequency");
  s.measurement_frequency = r.U32("measurement frequency");

  const uint16_t encoders = r.U16("number of encoders");
  if (r.ok() && r.remaining() < size_t{encoders} * 6)
    r.Fail("declares " + std::to_string(encoders) + " encoders, payload ends after " +
           std::to_string(r.remaining() / 6));
  if (r.ok()) s.encoders.resize(encoders);
  for (size_t i = 0; i < s.encoders.size() && r.ok(); ++i) {
    s.encoders[i].position_ticks = r.U32("encoder position");
    s.encoders[i].speed = r.U16("encoder speed");
  }

  // A channel header is 21 bytes: checking the count against it bounds the allocation.
  const uint16_t n16 = r.U16("number of 16-bit channels");
  if (r.ok() && r.remaining() < size_t{n16} * 21)
    r.Fail("declares " + std::to_string(n16) + " 16-bit channels, payload ends after " +
           std::to_string(r.remaining() / 21) + " channel headers");
  if (r.ok()) s.channels16.resize(n16);
  for (size_t i = 0; i < s.channels16.size() && r.ok(); ++i)
    r.Channel(s.channels16[i], "channel " + std::to_string(i + 1));

  const uint16_t n8 = r.U16("number of 8-bit channels");
  if (r.ok() && r.remaining() < size_t{n8} * 21)
    r.Fail("declares " + std::to_string(n8) + " 8-bit channels, payload ends after " +
           std::to_string(r.remaining() / 21) + " channel headers");
  if (r.ok()) s.channels8.resize(n8);
  for (size_t i = 0; i < s.channels8.size() && r.ok(); ++i)
    r.Channel(s.channels8[i], "8-bit channel " + std::to_string(i + 1));

  if (r.Flag("position flag")) {
    LmdPosition p;
    p.x = r.F32("position x");
    p.y = r.F32("position y");
    p.z = r.F32("position z");
    p.rot_x = r.F32("rotation x");
    p.rot_y = r.F32("rotation y");
    p.rot_z = r.F32("rotation z");
    p.rotation_type = r.U8("rotation type");
    p.transmits_name = r.U8("transmit-name flag");
    s.position = p;
  }
  if (r.Flag("name flag")) {
    const uint8_t length = r.U8("name length");
    s.device_name = r.Chars(length, "device name");
  }
  if (r.Flag("comment flag")) {
    const uint8_t length = r.U8("comment length");
    s.comment = r.Chars(length, "comment");
  }
  if (r.Flag("time flag")) {
    LmdTime t;
    t.year = r.U16("time year");
    t.month = r.U8("time month");
    t.day = r.U8("time day");
    t.hour = r.U8("time hour");
    t.minute = r.U8("time minute");
    t.second = r.U8("time second");
    t.microsecond = r.U32("time microsecond");
    s.time = t;
  }
  if (r.Flag("event flag")) {
    LmdEvent e;
    e.type = r.Chars(4, "event type");
    e.encoder_ticks = r.U32("event encoder position");
    e.time_us = r.U32("event time");
    e.angle = r.I32("event angle");
    s.event = e;
  }
  if (r.ok() && r.remaining() > 0)
    r.Fail(std::to_string(r.remaining()) + " unexpected bytes after the event block at offset " +
           std::to_string(r.pos()));
  if (!r.ok()) return DataLoss(r.error());
  return s;
}

Status ValidateLmdScanData(const LmdScanData& scan) {
  if (scan.command_type != "sSN" && scan.command_type != "sRA")
    return InvalidArgument("LMDscandata command_type = '" + scan.command_type +
                           "', must be 'sSN' or 'sRA'");
  if (scan.encoders.size() > std::numeric_limits<uint16_t>::max())
    return InvalidArgument("LMDscandata has " + std::to_string(scan.encoders.size()) +
                           " encoders, at most 65535");
  if (scan.channels16.size() > std::numeric_limits<uint16_t>::max() ||
      scan.channels8.size() > std::numeric_limits<uint16_t>::max())
    return InvalidArgument("LMDscandata has more than 65535 channels of one width");
  for (size_t i = 0; i < scan.channels16.size(); ++i)
    if (Status st = ValidateChannel(scan.channels16[i], "channel " + std::to_string(i + 1));
        !st.ok())
      return st;
  for (size_t i = 0; i < scan.channels8.size(); ++i)
    if (Status st = ValidateChannel(scan.channels8[i], "8-bit channel " + std::to_string(i + 1));
        !st.ok())
      return st;
  if (scan.device_name && scan.device_name->size() > 255)
    return InvalidArgument("LMDscandata device name has " +
                           std::to_string(scan.device_name->size()) + " characters, at most 255");
  if (scan.comment && scan.comment->size() > 255)
    return InvalidArgument("LMDscandata comment has " + std::to_string(scan.comment->size()) +
                           " characters, at most 255");
  if (scan.event && scan.event->type.size() != 4)
    return InvalidArgument("LMDscandata event type '" + scan.event->type + "' has " +
                           std::to_string(scan.event->type.size()) + " characters, must have 4");
  return {};
}

std::vector<uint8_t> SerializeLmdScanData(const LmdScanData& s) {
  assert(ValidateLmdScanData(s).ok());
  ColaBWriter w;
  w.Ascii(s.command_type).Ascii(" ").Ascii(kScanDataName).Ascii(" ");
  w.U16(s.version).U16(s.device_number).U32(s.serial_number);
  w.U8(s.device_status[0]).U8(s.device_status[1]);
  w.U16(s.telegram_counter).U16(s.scan_counter);
  w.U32(s.time_since_startup_us).U32(s.time_of_transmission_us);
  w.U8(s.inputs_status[0]).U8(s.inputs_status[1]);
  w.U8(s.outputs_status[0]).U8(s.outputs_status[1]);
  w.U16(s.layer_angle).U32(s.scan_frequency).U32(s.measurement_frequency);
  w.U16(static_cast<uint16_t>(s.encoders.size()));
  for (const auto& e : s.encoders) w.U32(e.position_ticks).U16(e.speed);
  w.U16(static_cast<uint16_t>(s.channels16.size()));
  for (const auto& ch : s.channels16) WriteChannel(w, ch);
  w.U16(static_cast<uint16_t>(s.channels8.size()));
  for (const auto& ch : s.channels8) WriteChannel(w, ch);
  w.U16(s.position ? 1 : 0);
  if (s.position) {
    const auto& p = *s.position;
    w.F32(p.x).F32(p.y).F32(p.z).F32(p.rot_x).F32(p.rot_y).F32(p.rot_z);
    w.U8(p.rotation_type).U8(p.transmits_name);
  }
  w.U16(s.device_name ? 1 : 0);
  if (s.device_name) w.U8(static_cast<uint8_t>(s.device_name->size())).Ascii(*s.device_name);
  w.U16(s.comment ? 1 : 0);
  if (s.comment) w.U8(static_cast<uint8_t>(s.comment->size())).Ascii(*s.comment);
  w.U16(s.time ? 1 : 0);
  if (s.time) {
    const auto& t = *s.time;
    w.U16(t.year).U8(t.month).U8(t.day).U8(t.hour).U8(t.minute).U8(t.second).U32(t.microsecond);
  }
  w.U16(s.event ? 1 : 0);
  if (s.event)
    w.Ascii(s.event->type).U32(s.event->encoder_ticks).U32(s.event->time_us).I32(s.event->angle);
  return w.Take();
}

const char* ReplyKindName(ReplyKind kind) {
  switch (kind) {
    case ReplyKind::kScanData:
      return "scan_data";
    case ReplyKind::kMethodAnswer:
      return "method_answer";
    case ReplyKind::kWriteAnswer:
      return "write_answer";
    case ReplyKind::kEventAnswer:
      return "event_answer";
    case ReplyKind::kReadAnswer:
      return "read_answer";
    case ReplyKind::kError:
      return "error";
    case ReplyKind::kOther:
      return "other";
  }
  return "unknown";
}

Expected<Reply> ParseReply(std::span<const uint8_t> payload) {
  if (payload.empty()) return DataLoss("CoLa-B payload is empty");
  if (payload.size() < 3)
    return DataLoss("CoLa-B payload '" + Printable(payload) +
                    "' is shorter than a command type (3 bytes)");
  Reply reply;
  reply.command_type.assign(payload.begin(), payload.begin() + 3);
  const std::string& type = reply.command_type;

  if (type == "sFA") {
    // sick_scan_xd (SopasBase::receiveAnswer_CoLa_B) reads the code as u16 right after "sFA";
    // the CoLa-A form is "sFA <hex>". Accept "sFA" u16, "sFA " u16, "sFA" u8 and "sFA <hex>".
    auto rest = payload.subspan(3);
    auto u16 = [](std::span<const uint8_t> b) { return static_cast<uint16_t>(b[0] << 8 | b[1]); };
    bool ascii_hex = rest.size() >= 2 && rest.size() <= 5 && rest[0] == ' ';
    for (size_t i = 1; ascii_hex && i < rest.size(); ++i) ascii_hex = std::isxdigit(rest[i]) != 0;
    if (ascii_hex) {
      reply.error_code =
          static_cast<uint16_t>(std::stoul(std::string(rest.begin() + 1, rest.end()), nullptr, 16));
    } else if (rest.size() == 2) {
      reply.error_code = u16(rest);
    } else if (rest.size() == 3 && rest[0] == ' ') {
      reply.error_code = u16(rest.subspan(1));
    } else if (rest.size() == 1) {
      reply.error_code = rest[0];
    } else {
      return DataLoss("CoLa-B sFA reply '" + Printable(payload) + "' carries no error code");
    }
    reply.kind = ReplyKind::kError;
    reply.error_name = SopasErrorName(reply.error_code);
    return reply;
  }

  if (payload.size() > 3 && payload[3] == ' ') {
    size_t end = 4;
    while (end < payload.size() && payload[end] != ' ') ++end;
    reply.name.assign(payload.begin() + 4, payload.begin() + static_cast<std::ptrdiff_t>(end));
    if (end < payload.size())
      reply.arguments.assign(payload.begin() + static_cast<std::ptrdiff_t>(end) + 1, payload.end());
  } else if (payload.size() > 3) {
    reply.arguments.assign(payload.begin() + 3, payload.end());
  }

  if ((type == "sSN" || type == "sRA") && reply.name == kScanDataName) {
    auto scan = ParseLmdScanData(payload);
    if (!scan.ok()) return scan.status();
    reply.kind = ReplyKind::kScanData;
    reply.scan = std::move(scan).value();
    reply.arguments.clear();  // they are in `scan`
    return reply;
  }
  if (type == "sAN")
    reply.kind = ReplyKind::kMethodAnswer;
  else if (type == "sWA")
    reply.kind = ReplyKind::kWriteAnswer;
  else if (type == "sEA")
    reply.kind = ReplyKind::kEventAnswer;
  else if (type == "sRA")
    reply.kind = ReplyKind::kReadAnswer;
  else
    reply.kind = ReplyKind::kOther;
  return reply;
}

const char* SopasErrorName(uint16_t code) {
  // SICKAG/sick_scan_xd driver/src/tcp/SopasBase.cpp, convertSopasErrorCodeToText. The last two
  // are written there as 0x19 (25) and 0x20 (32); 26..31 are unnamed. Kept as sick_scan_xd has
  // them.
  switch (code) {
    case 0:
      return "Sopas_Ok";
    case 1:
      return "Sopas_Error_METHODIN_ACCESSDENIED";
    case 2:
      return "Sopas_Error_METHODIN_UNKNOWNINDEX";
    case 3:
      return "Sopas_Error_VARIABLE_UNKNOWNINDEX";
    case 4:
      return "Sopas_Error_LOCALCONDITIONFAILED";
    case 5:
      return "Sopas_Error_INVALID_DATA";
    case 6:
      return "Sopas_Error_UNKNOWN_ERROR";
    case 7:
      return "Sopas_Error_BUFFER_OVERFLOW";
    case 8:
      return "Sopas_Error_BUFFER_UNDERFLOW";
    case 9:
      return "Sopas_Error_ERROR_UNKNOWN_TYPE";
    case 10:
      return "Sopas_Error_VARIABLE_WRITE_ACCESSDENIED";
    case 11:
      return "Sopas_Error_UNKNOWN_CMD_FOR_NAMESERVER";
    case 12:
      return "Sopas_Error_UNKNOWN_COLA_COMMAND";
    case 13:
      return "Sopas_Error_METHODIN_SERVER_BUSY";
    case 14:
      return "Sopas_Error_FLEX_OUT_OF_BOUNDS";
    case 15:
      return "Sopas_Error_EVENTREG_UNKNOWNINDEX";
    case 16:
      return "Sopas_Error_COLA_A_VALUE_OVERFLOW";
    case 17:
      return "Sopas_Error_COLA_A_INVALID_CHARACTER";
    case 18:
      return "Sopas_Error_OSAI_NO_MESSAGE";
    case 19:
      return "Sopas_Error_OSAI_NO_ANSWER_MESSAGE";
    case 20:
      return "Sopas_Error_INTERNAL";
    case 21:
      return "Sopas_Error_HubAddressCorrupted";
    case 22:
      return "Sopas_Error_HubAddressDecoding";
    case 23:
      return "Sopas_Error_HubAddressAddressExceeded";
    case 24:
      return "Sopas_Error_HubAddressBlankExpected";
    case 0x19:
      return "Sopas_Error_AsyncMethodsAreSuppressed";
    case 0x20:
      return "Sopas_Error_ComplexArraysNotSupported";
    default:
      return "(unknown_Sopas_error_code)";
  }
}

}  // namespace stevedore::sensors::lms4000
