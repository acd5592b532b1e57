#include "vision/scan.hpp"

#include <cmath>

namespace stevedore {

const char* ReturnStatusName(ReturnStatus status) {
  switch (status) {
    case ReturnStatus::kValid:
      return "valid";
    case ReturnStatus::kNoEcho:
      return "no_echo";
    case ReturnStatus::kOutOfRange:
      return "out_of_range";
    case ReturnStatus::kDazzled:
      return "dazzled";
    case ReturnStatus::kInvalid:
      return "invalid";
  }
  return "unknown";
}

bool ProfileInfo::operator==(const ProfileInfo& o) const {
  auto same = [](double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; };
  return device_time_us == o.device_time_us && host_time_us == o.host_time_us &&
         encoder_ticks == o.encoder_ticks && same(sweep_angle_rad, o.sweep_angle_rad) &&
         same(sweep_position_m, o.sweep_position_m);
}

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
}

Scan Scan::Organised(int rows, int cols) {
  Scan scan;
  scan.points->width = static_cast<uint32_t>(cols);
  scan.points->height = static_cast<uint32_t>(rows);
  scan.points->points.assign(static_cast<size_t>(rows) * cols, pcl::PointXYZ(kNaN, kNaN, kNaN));
  scan.points->is_dense = false;
  scan.status.assign(scan.size(), ReturnStatus::kNoEcho);
  return scan;
}

Scan Scan::Unorganised(size_t n) {
  Scan scan;
  scan.points->points.assign(n, pcl::PointXYZ(kNaN, kNaN, kNaN));
  scan.points->width = static_cast<uint32_t>(n);
  scan.points->height = 1;
  scan.points->is_dense = false;
  return scan;
}

size_t Scan::CountValid() const {
  size_t n = 0;
  for (size_t i = 0; i < size(); ++i) n += IsValid(i) ? 1 : 0;
  return n;
}

void Scan::Invalidate(size_t i, ReturnStatus why) {
  if (status.empty()) {
    status.resize(size());
    for (size_t j = 0; j < size(); ++j)
      status[j] = IsValid(j) ? ReturnStatus::kValid : ReturnStatus::kInvalid;
  }
  (*points)[i] = pcl::PointXYZ(kNaN, kNaN, kNaN);
  status[i] = why;
  points->is_dense = false;
}

Status Scan::Validate() const {
  if (!points) return Internal("scan.points is null");
  const size_t n = size();
  if (static_cast<size_t>(points->width) * points->height != n)
    return Internal("scan: width " + std::to_string(points->width) + " x height " +
                    std::to_string(points->height) + " != " + std::to_string(n) + " points");
  auto check = [n](const char* name, size_t got) -> Status {
    if (got != 0 && got != n)
      return Internal(std::string("scan.") + name + " has " + std::to_string(got) +
                      " entries for " + std::to_string(n) + " points");
    return {};
  };
  if (Status s = check("intensity", intensity.size()); !s.ok()) return s;
  if (Status s = check("rgb", rgb.size()); !s.ok()) return s;
  if (Status s = check("label", label.size()); !s.ok()) return s;
  if (Status s = check("status", status.size()); !s.ok()) return s;
  if (!profiles.empty() && profiles.size() != points->height)
    return Internal("scan.profiles has " + std::to_string(profiles.size()) + " entries for " +
                    std::to_string(points->height) + " rows");
  for (size_t i = 0; i < status.size(); ++i) {
    const auto& p = (*points)[i];
    if (status[i] != ReturnStatus::kValid &&
        !(std::isnan(p.x) && std::isnan(p.y) && std::isnan(p.z)))
      return Internal("scan point " + std::to_string(i) + " is " + ReturnStatusName(status[i]) +
                      " but has finite coordinates");
  }
  return {};
}

}  // namespace stevedore
