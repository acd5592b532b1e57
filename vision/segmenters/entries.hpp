#pragma once
// Internal: the registry entry of each implemented segmenter (defined beside its algorithm).
// An entry runs its method from Params{} with text overrides applied through the method's
// parameter table (core/param_table.hpp), the one place its bounds live.

#include <functional>
#include <string>

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/registry.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore::segmenters {

/// Applies text overrides to `p`: NOT_FOUND naming the method's parameters for an unknown key,
/// INVALID_ARGUMENT naming "method.key" for a malformed value. Bounds are not checked here
/// (Validate() does that).
template <typename P>
Status ApplyOverrides(const ParamTable<P>& table,
                      const ParamOverrides& overrides,
                      const std::string& method,
                      P& p) {
  for (const auto& [key, value] : overrides) {
    const ParamRow<P>* row = FindParam(table, key);
    if (!row) {
      std::string known;
      for (const auto& r : table) known += (known.empty() ? "" : ", ") + r.name;
      return NotFound(method + " has no parameter '" + key + "' (it has: " + known + ")");
    }
    if (Status s = row->set(p, value); !s.ok()) return {s.code(), method + "." + s.message()};
  }
  return {};
}

/// The rows several segmenters share, written once with their bounds' reasons.
template <typename P>
ParamRow<P> ThreadsRow() {
  return Row("threads", &P::threads, "", Closed(0, 256), "ours",
             "0 = all cores; results do not depend on it (bounded as the normals' threads).");
}
template <typename P>
ParamRow<P> NormalRadiusRow() {
  return Row("normal_radius_m", &P::normal_radius_m, "m", OpenClosed(0, 0.05), "[Thesis] 4.1.3",
             "Normal support radius; at most 5 cm, a quarter of the smallest carton face: a "
             "wider support rounds the face edges, and on unorganised scans every point within "
             "it is read.");
}

/// A registry entry: the description and a runner over text overrides.
struct Entry {
  SegmenterInfo info;
  std::function<Status(const ParamOverrides&)> check;
  std::function<PlaneSegmentation(const Scan&, const ParamOverrides&)> run;
};

template <typename P, typename Fn>
Entry MakeEntry(SegmenterInfo info, const ParamTable<P>& table, Fn segment) {
  static const P defaults{};  // named: GCC 12 warns falsely (-Wmaybe-uninitialized) on temporaries
  info.params = ListParams(table, defaults, defaults);
  Entry e;
  e.info = info;
  const std::string name = info.name;
  e.check = [&table, name](const ParamOverrides& o) -> Status {
    P p;
    if (Status s = ApplyOverrides(table, o, name, p); !s.ok()) return s;
    return p.Validate();
  };
  e.run = [&table, name, segment](const Scan& scan, const ParamOverrides& o) {
    P p;
    if (Status s = ApplyOverrides(table, o, name, p); !s.ok()) {
      PlaneSegmentation r;
      r.method = name;
      r.status = s;
      return r;
    }
    return segment(scan, p);
  };
  return e;
}

Entry RansacEntry();
Entry RegionGrowingEntry();
Entry ConditionalEuclideanEntry();
Entry DifferenceOfNormalsEntry();
Entry SupervoxelEntry();
Entry ColorRegionGrowingEntry();
Entry GrgEntry();
Entry GraphSegmentationEntry();
Entry SegmentGrowingEntry();

}  // namespace stevedore::segmenters
