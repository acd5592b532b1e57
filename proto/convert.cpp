#include "convert.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "vision/pose/orientation.hpp"

namespace stevedore::wire {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string Count(size_t have, size_t want) {
  return "has " + std::to_string(have) + ", expected " + std::to_string(want);
}

Status CheckPointCount(uint64_t rows,
                       uint64_t cols,
                       const ScanLimits& limits,
                       const std::string& field) {
  if (rows == 0 || cols == 0) {
    return InvalidArgument(field + ".rows * " + field + ".cols = 0: the scan is empty");
  }
  const uint64_t n = rows * cols;
  if (n > limits.max_points) {
    return ResourceExhausted(field + ".rows * " + field + ".cols = " + std::to_string(n) +
                             " points, more than the limit of " +
                             std::to_string(limits.max_points));
  }
  return {};
}

ProfileInfo ProfileFromProto(const v1::Profile& p) {
  ProfileInfo info;
  info.device_time_us = p.device_time_us();
  info.host_time_us = p.host_time_us();
  info.encoder_ticks = p.encoder_ticks();
  info.sweep_angle_rad = p.sweep_angle_rad();
  info.sweep_position_m = p.sweep_position_m();
  return info;
}

void ProfileToProto(const ProfileInfo& info, v1::Profile* p) {
  p->set_device_time_us(info.device_time_us);
  p->set_host_time_us(info.host_time_us);
  p->set_encoder_ticks(info.encoder_ticks);
  p->set_sweep_angle_rad(info.sweep_angle_rad);
  p->set_sweep_position_m(info.sweep_position_m);
}

// Copies points [first, first + count) of the arrays into the scan, checking lengths.
Status CopyPoints(const float* xyz,
                  size_t xyz_size,
                  const float* intensity,
                  size_t intensity_size,
                  const std::string& rgb,
                  const uint32_t* label,
                  size_t label_size,
                  const std::string& status,
                  size_t first,
                  size_t count,
                  bool has_intensity,
                  bool has_rgb,
                  bool has_label,
                  bool has_status,
                  const std::string& field,
                  Scan& scan) {
  if (xyz_size != 3 * count) {
    return InvalidArgument(field + ".xyz_m " + Count(xyz_size, 3 * count) +
                           " floats (3 per point)");
  }
  auto check = [&](bool has, size_t size, size_t per, const char* name) -> Status {
    const size_t want = has ? per * count : 0;
    if (size != want) {
      return InvalidArgument(field + "." + name + " " + Count(size, want) +
                             (has ? "" : " (the header declares no such attribute)"));
    }
    return {};
  };
  for (const Status& s :
       {check(has_intensity, intensity_size, 1, "intensity"), check(has_rgb, rgb.size(), 3, "rgb"),
        check(has_label, label_size, 1, "label"), check(has_status, status.size(), 1, "status")}) {
    if (!s.ok()) return s;
  }
  for (size_t k = 0; k < count; ++k) {
    const size_t i = first + k;
    if (has_status) {
      const auto code = static_cast<uint8_t>(status[k]);
      if (code > static_cast<uint8_t>(ReturnStatus::kInvalid)) {
        return InvalidArgument(field + ".status[" + std::to_string(k) +
                               "] = " + std::to_string(code) + ", must be a ReturnStatus (0..4)");
      }
      scan.status[i] = static_cast<ReturnStatus>(code);
    }
    auto& p = (*scan.points)[i];
    p.x = xyz[3 * k];
    p.y = xyz[3 * k + 1];
    p.z = xyz[3 * k + 2];
    const bool finite = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
    const bool marked_invalid = has_status && scan.status[i] != ReturnStatus::kValid;
    if (!finite || marked_invalid) {
      p.x = p.y = p.z = kNaN;
      if (has_status && scan.status[i] == ReturnStatus::kValid)
        scan.status[i] = ReturnStatus::kInvalid;
    }
    if (has_intensity) scan.intensity[i] = intensity[k];
    if (has_rgb) {
      scan.rgb[i] = Rgb{static_cast<uint8_t>(rgb[3 * k]), static_cast<uint8_t>(rgb[3 * k + 1]),
                        static_cast<uint8_t>(rgb[3 * k + 2])};
    }
    if (has_label) scan.label[i] = label[k];
  }
  return {};
}

Scan MakeScan(uint32_t rows,
              uint32_t cols,
              bool has_intensity,
              bool has_rgb,
              bool has_label,
              bool has_status,
              const std::string& frame_id) {
  Scan scan = rows > 1 ? Scan::Organised(static_cast<int>(rows), static_cast<int>(cols))
                       : Scan::Unorganised(cols);
  scan.status.clear();
  if (has_status) scan.status.assign(scan.size(), ReturnStatus::kValid);
  if (has_intensity) scan.intensity.assign(scan.size(), 0.0f);
  if (has_rgb) scan.rgb.assign(scan.size(), Rgb{});
  if (has_label) scan.label.assign(scan.size(), 0);
  scan.frame_id = frame_id.empty() ? "sensor" : frame_id;
  return scan;
}

template <typename Profiles>
Status SetProfiles(const Profiles& profiles, uint32_t rows, const std::string& field, Scan& scan) {
  if (profiles.empty()) return {};
  if (static_cast<size_t>(profiles.size()) != rows || rows < 2) {
    return InvalidArgument(field + ".profiles " + Count(profiles.size(), rows < 2 ? 0 : rows) +
                           " (one per row of an organised scan)");
  }
  scan.profiles.reserve(rows);
  for (const auto& p : profiles) scan.profiles.push_back(ProfileFromProto(p));
  return {};
}

void SetVector(const Eigen::Vector3d& v, v1::Vector3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

void SetPose(const Eigen::Vector3d& origin, const Eigen::Matrix3d& R, v1::Pose* out) {
  SetVector(origin, out->mutable_position_m());
  const Eigen::Vector4d q = QuaternionWxyzFromRotation(R);
  auto* o = out->mutable_orientation();
  o->set_w(q[0]);
  o->set_x(q[1]);
  o->set_y(q[2]);
  o->set_z(q[3]);
}

constexpr double kRadToDeg = 180.0 / M_PI;

}  // namespace

Expected<Scan> ScanFromProto(const v1::Scan& msg,
                             const ScanLimits& limits,
                             const std::string& field) {
  if (Status s = CheckPointCount(msg.rows(), msg.cols(), limits, field); !s.ok()) return s;
  const size_t n = static_cast<size_t>(msg.rows()) * msg.cols();
  Scan scan = MakeScan(msg.rows(), msg.cols(), !msg.intensity().empty(), !msg.rgb().empty(),
                       !msg.label().empty(), !msg.status().empty(), msg.frame_id());
  Status s = CopyPoints(msg.xyz_m().data(), msg.xyz_m().size(), msg.intensity().data(),
                        msg.intensity().size(), msg.rgb(), msg.label().data(), msg.label().size(),
                        msg.status(), 0, n, scan.HasIntensity(), scan.HasRgb(), scan.HasLabel(),
                        !scan.status.empty(), field, scan);
  if (!s.ok()) return s;
  if (s = SetProfiles(msg.profiles(), msg.rows(), field, scan); !s.ok()) return s;
  return scan;
}

void ScanToProto(const Scan& scan, v1::Scan* msg) {
  msg->Clear();
  msg->set_frame_id(scan.frame_id);
  msg->set_rows(static_cast<uint32_t>(scan.points->height));
  msg->set_cols(static_cast<uint32_t>(scan.points->width));
  auto* xyz = msg->mutable_xyz_m();
  xyz->Resize(static_cast<int>(3 * scan.size()), 0.0f);
  for (size_t i = 0; i < scan.size(); ++i) {
    const auto& p = (*scan.points)[i];
    xyz->Set(static_cast<int>(3 * i), p.x);
    xyz->Set(static_cast<int>(3 * i + 1), p.y);
    xyz->Set(static_cast<int>(3 * i + 2), p.z);
  }
  msg->mutable_intensity()->Add(scan.intensity.begin(), scan.intensity.end());
  if (scan.HasRgb()) {
    std::string rgb(3 * scan.size(), '\0');
    for (size_t i = 0; i < scan.size(); ++i) {
      rgb[3 * i] = static_cast<char>(scan.rgb[i].r);
      rgb[3 * i + 1] = static_cast<char>(scan.rgb[i].g);
      rgb[3 * i + 2] = static_cast<char>(scan.rgb[i].b);
    }
    msg->set_rgb(std::move(rgb));
  }
  msg->mutable_label()->Add(scan.label.begin(), scan.label.end());
  if (!scan.status.empty()) {
    std::string status(scan.status.size(), '\0');
    for (size_t i = 0; i < scan.status.size(); ++i) status[i] = static_cast<char>(scan.status[i]);
    msg->set_status(std::move(status));
  }
  for (const auto& p : scan.profiles) ProfileToProto(p, msg->add_profiles());
}

std::vector<v1::ScanChunk> ScanToChunks(const Scan& scan, size_t points_per_chunk) {
  points_per_chunk = std::max<size_t>(points_per_chunk, 1);
  std::vector<v1::ScanChunk> chunks;
  for (size_t first = 0; first < scan.size() || chunks.empty(); first += points_per_chunk) {
    v1::ScanChunk& c = chunks.emplace_back();
    if (first == 0) {
      auto* h = c.mutable_header();
      h->set_frame_id(scan.frame_id);
      h->set_rows(static_cast<uint32_t>(scan.points->height));
      h->set_cols(static_cast<uint32_t>(scan.points->width));
      h->set_has_intensity(scan.HasIntensity());
      h->set_has_rgb(scan.HasRgb());
      h->set_has_label(scan.HasLabel());
      h->set_has_status(!scan.status.empty());
      for (const auto& p : scan.profiles) ProfileToProto(p, h->add_profiles());
    }
    const size_t count = std::min(points_per_chunk, scan.size() - std::min(first, scan.size()));
    c.set_first_point(first);
    c.mutable_xyz_m()->Reserve(static_cast<int>(3 * count));
    for (size_t i = first; i < first + count; ++i) {
      const auto& p = (*scan.points)[i];
      c.add_xyz_m(p.x);
      c.add_xyz_m(p.y);
      c.add_xyz_m(p.z);
      if (scan.HasIntensity()) c.add_intensity(scan.intensity[i]);
      if (scan.HasLabel()) c.add_label(scan.label[i]);
    }
    if (scan.HasRgb()) {
      std::string rgb(3 * count, '\0');
      for (size_t k = 0; k < count; ++k) {
        rgb[3 * k] = static_cast<char>(scan.rgb[first + k].r);
        rgb[3 * k + 1] = static_cast<char>(scan.rgb[first + k].g);
        rgb[3 * k + 2] = static_cast<char>(scan.rgb[first + k].b);
      }
      c.set_rgb(std::move(rgb));
    }
    if (!scan.status.empty()) {
      std::string status(count, '\0');
      for (size_t k = 0; k < count; ++k) status[k] = static_cast<char>(scan.status[first + k]);
      c.set_status(std::move(status));
    }
    if (count == 0) break;
  }
  return chunks;
}

Status ScanAssembler::Add(const v1::ScanChunk& chunk) {
  const std::string field = "chunk[" + std::to_string(chunks_) + "]";
  ++chunks_;
  if (!have_header_) {
    if (!chunk.has_header()) {
      return InvalidArgument(field + ".header is missing: the first chunk carries the header");
    }
    header_ = chunk.header();
    if (Status s = CheckPointCount(header_.rows(), header_.cols(), limits_, field + ".header");
        !s.ok()) {
      return s;
    }
    // No points yet: they are allocated as they arrive (GrowTo), so a header alone costs
    // nothing however many points it announces.
    scan_ = MakeScan(1, 0, false, false, false, false, header_.frame_id());
    if (Status s = SetProfiles(header_.profiles(), header_.rows(), field + ".header", scan_);
        !s.ok()) {
      return s;
    }
    expected_ = static_cast<size_t>(header_.rows()) * header_.cols();
    have_header_ = true;
  } else if (chunk.has_header()) {
    return InvalidArgument(field + ".header: only the first chunk may carry a header");
  }
  if (chunk.first_point() != received_) {
    return InvalidArgument(field + ".first_point = " + std::to_string(chunk.first_point()) +
                           ", expected " + std::to_string(received_) +
                           " (chunks must arrive in order, without gaps)");
  }
  if (chunk.xyz_m().size() % 3 != 0) {
    return InvalidArgument(field + ".xyz_m has " + std::to_string(chunk.xyz_m().size()) +
                           " floats, not a multiple of 3");
  }
  const size_t count = static_cast<size_t>(chunk.xyz_m().size()) / 3;
  if (received_ + count > expected_) {
    return InvalidArgument(
        field + " brings the upload to " + std::to_string(received_ + count) +
        " points, more than the header's rows * cols = " + std::to_string(expected_));
  }
  GrowTo(received_ + count);
  Status s =
      CopyPoints(chunk.xyz_m().data(), chunk.xyz_m().size(), chunk.intensity().data(),
                 chunk.intensity().size(), chunk.rgb(), chunk.label().data(), chunk.label().size(),
                 chunk.status(), received_, count, header_.has_intensity(), header_.has_rgb(),
                 header_.has_label(), header_.has_status(), field, scan_);
  if (!s.ok()) return s;
  received_ += count;
  return {};
}

Expected<Scan> ScanAssembler::Finish() {
  if (!have_header_) return InvalidArgument("upload: no chunk arrived");
  if (received_ != expected_) {
    return InvalidArgument("upload ended after " + std::to_string(received_) + " of " +
                           std::to_string(expected_) + " points (header.rows * header.cols)");
  }
  have_header_ = false;
  const bool organised = header_.rows() > 1;
  scan_.points->width = organised ? header_.cols() : static_cast<uint32_t>(expected_);
  scan_.points->height = organised ? header_.rows() : 1;
  scan_.points->is_dense = false;
  return std::move(scan_);
}

void ScanAssembler::GrowTo(size_t n) {
  // Capacity doubles with the data, never beyond what the header declared: the memory of an
  // upload is at most twice what arrived and at most the finished scan.
  auto grow = [&](auto& v, bool wanted) {
    if (!wanted) return;
    if (n > v.capacity()) v.reserve(std::min(expected_, std::max(n, 2 * v.capacity())));
    v.resize(n);
  };
  grow(scan_.points->points, true);
  grow(scan_.intensity, header_.has_intensity());
  grow(scan_.rgb, header_.has_rgb());
  grow(scan_.label, header_.has_label());
  grow(scan_.status, header_.has_status());
}

void DetectionToProto(const Detection& det,
                      const Scan& scan,
                      const ResultOptions& options,
                      v1::DetectResult* msg) {
  msg->set_status_code(StatusCodeName(det.status.code()));
  msg->set_status_message(det.status.message());
  msg->set_rows(static_cast<uint32_t>(scan.points->height));
  msg->set_cols(static_cast<uint32_t>(scan.points->width));
  msg->set_num_points(scan.size());
  msg->set_num_valid_points(scan.CountValid());
  if (det.frame.status.ok()) {
    auto* pf = msg->mutable_pile_frame();
    SetPose(det.frame.T_sensor_pile.translation(), det.frame.T_sensor_pile.rotation(),
            pf->mutable_pose_sensor());
    pf->set_axes_from_container(det.frame.axes_from_container);
    pf->set_inliers(det.frame.inliers);
  }
  for (const DetectedBox& b : det.boxes) {
    v1::Box* out = msg->add_boxes();
    out->set_id(static_cast<uint32_t>(b.id));
    const Eigen::Isometry3d T = b.T_sensor_face();
    SetPose(T.translation(), T.rotation(), out->mutable_pose_sensor());
    out->set_width_m(b.width);
    out->set_height_m(b.height);
    if (std::isfinite(b.depth_m)) out->set_depth_m(b.depth_m);  // unknown: absent, not NaN
    out->set_depth_source(b.depth_source);
    out->set_inlier_count(static_cast<uint32_t>(b.inlier_count));
    out->set_coverage(b.coverage);
    out->set_catalogue_entry(b.catalogue_entry);
    out->set_refined(b.refined);
    out->set_pick_rank(static_cast<uint32_t>(b.pick_rank));
    out->set_not_pickable_reason(b.not_pickable_reason);
    SetVector(b.normal, out->mutable_normal());
    SetVector(b.x_axis, out->mutable_x_axis());
    SetVector(b.centroid, out->mutable_centroid_m());
    SetVector(b.rpy_rad * kRadToDeg, out->mutable_rpy_deg());
    out->set_alpha_deg(b.alpha_deg);
    out->set_num_points(static_cast<uint32_t>(b.num_points));
    out->set_plane_rmse_m(b.plane_rmse_m);
    out->set_fill(b.fill);
    out->set_confidence(b.confidence);
  }
  for (const RejectedCandidate& r : det.rejected) {
    v1::RejectedCandidate* out = msg->add_rejected();
    out->set_image_label(static_cast<uint32_t>(r.image_label));
    out->set_reason(r.reason);
    SetVector(r.center, out->mutable_center_m());
    out->set_num_points(static_cast<uint32_t>(r.num_points));
  }
  auto convention = ParseEulerConvention(options.euler_convention);
  const EulerConvention euler = convention.ok() ? convention.value() : EulerConvention::kZyxKukaAbc;
  msg->set_has_base(det.has_base);
  if (det.has_base) {
    SetPose(det.T_base_sensor.translation(), det.T_base_sensor.rotation(),
            msg->mutable_base_sensor());
  }
  for (const PickTarget& p : det.picks) {
    v1::PickTarget* out = msg->add_picks();
    out->set_box_id(static_cast<uint32_t>(p.box_id));
    out->set_rank(static_cast<uint32_t>(p.rank));
    SetPose(p.T_sensor_face.translation(), p.T_sensor_face.rotation(), out->mutable_pose_sensor());
    out->set_has_base(p.has_base);
    if (p.has_base) {
      SetPose(p.T_base_face.translation(), p.T_base_face.rotation(), out->mutable_pose_base());
    }
    out->set_score(p.score);
    out->set_free_now(p.free_now);
    for (const DetectedBox& b : det.boxes) {
      if (b.id != p.box_id) continue;
      SetVector(Eigen::Vector3d(b.width, b.height, b.depth_m), out->mutable_size_m());
    }
    out->set_euler_convention(EulerConventionName(euler));
    const Eigen::Matrix3d R = p.has_base ? p.T_base_face.rotation() : p.T_sensor_face.rotation();
    for (double a : RotationToValues(R, euler)) out->add_euler_deg(a * kRadToDeg);
  }
  for (int id : det.pick_order) msg->add_pick_order(static_cast<uint32_t>(id));
  for (const auto& [stage, ms] : det.timing_ms) {
    v1::StageTiming* t = msg->add_timing_ms();
    t->set_stage(stage);
    t->set_ms(ms);
  }
  if (options.include_point_labels) {
    msg->mutable_point_labels()->Add(det.point_labels.begin(), det.point_labels.end());
  }
}

std::vector<std::string> Assignments(
    const google::protobuf::RepeatedPtrField<v1::ParameterValue>& values) {
  std::vector<std::string> out;
  out.reserve(static_cast<size_t>(values.size()));
  for (const auto& v : values) out.push_back(v.name() + "=" + v.value());
  return out;
}

}  // namespace stevedore::wire
