#include "vision/pose/rectangle_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/select.hpp"

namespace stevedore {

namespace {

using Vec2 = Eigen::Vector2d;

double Cross(const Vec2& o, const Vec2& a, const Vec2& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

/// Andrew's monotone chain; counter-clockwise, no repeated end point, collinear points dropped.
std::vector<Vec2> ConvexHull(std::vector<Vec2> p) {
  std::sort(p.begin(), p.end(), [](const Vec2& a, const Vec2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return p;
  std::vector<Vec2> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && Cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

/// Extents of `p` along the unit direction u and its perpendicular: (lo_u, hi_u, lo_v, hi_v).
/// trim > 0: the trim and 1 - trim quantiles, widened for a uniform density (see the params).
Eigen::Vector4d Extents(const std::vector<Vec2>& p,
                        const Vec2& u,
                        double trim,
                        std::vector<double>& su,
                        std::vector<double>& sv) {
  const Vec2 v(-u.y(), u.x());
  su.resize(p.size());
  sv.resize(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    su[i] = p[i].dot(u);
    sv[i] = p[i].dot(v);
  }
  auto range = [trim](std::vector<double>& s) -> Eigen::Vector2d {
    if (trim <= 0) {
      const auto [lo, hi] = std::minmax_element(s.begin(), s.end());
      return {*lo, *hi};
    }
    const size_t n = s.size();
    const size_t i_lo = static_cast<size_t>(std::floor(trim * static_cast<double>(n - 1)));
    const size_t i_hi = n - 1 - i_lo;
    double lo, hi;
    if (i_lo == 0) {  // fewer than 1 / trim points (the orientation sweep): min and max
      const auto [mn, mx] = std::minmax_element(s.begin(), s.end());
      lo = *mn, hi = *mx;
    } else {
      std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(i_lo), s.end());
      lo = s[i_lo];
      std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(i_hi), s.end());
      hi = s[i_hi];
    }
    const double widen = (hi - lo) * trim / (1.0 - 2.0 * trim);
    return {lo - widen, hi + widen};
  };
  const Eigen::Vector2d a = range(su), b = range(sv);
  return {a(0), a(1), b(0), b(1)};
}

double Area(const Eigen::Vector4d& e) { return (e(1) - e(0)) * (e(3) - e(2)); }

}  // namespace

// Cost bounds: the robust orientation search evaluates 73 angles over at most
// max_orientation_points points; the coverage grid holds (side / coverage_cell_m)^2 cells, 2.25 M
// for a 1.5 m face at the 1 mm lower bound (PoseRefineParams bounds its copies alike).
const ParamTable<RectangleFitParams>& RectangleFitParamTable() {
  using P = RectangleFitParams;
  static const ParamTable<P> table = {
      Row("trim_fraction", &P::trim_fraction, "", ClosedOpen(0, 0.2), "ours",
          "Robust extents: share of the points allowed beyond each of the four sides; 0 = the "
          "exact minimum-area rectangle of all points."),
      Row("max_orientation_points", &P::max_orientation_points, "points", Closed(100, 100000),
          "ours", "Robust mode: the orientation is searched on at most this many points."),
      Row("coverage_cell_m", &P::coverage_cell_m, "m", Closed(0.001, 1), "ours",
          "Coverage grid cell; must exceed ~2 x the point spacing or scan-line gaps count as "
          "holes."),
  };
  return table;
}

Status RectangleFitParams::Validate() const {
  if (!up.allFinite() || !(up.norm() > 1e-9))
    return OutOfRange("rectangle_fit.up must be a finite non-zero vector");
  if (!x_reference.allFinite() || !(x_reference.norm() > 1e-9))
    return OutOfRange("rectangle_fit.x_reference must be a finite non-zero vector");
  return CheckParams(RectangleFitParamTable(), *this, "rectangle_fit.");
}

RectangleFitResult FitRectangle(const std::vector<Eigen::Vector3d>& points,
                                const Plane& plane,
                                const RectangleFitParams& params) {
  RectangleFitResult r;
  if (Status s = params.Validate(); !s.ok()) {
    r.status = InvalidArgument(s.message());
    return r;
  }
  if (!plane.normal.allFinite() || !std::isfinite(plane.d) ||
      std::abs(plane.normal.norm() - 1.0) > 1e-6) {
    r.status = InvalidArgument("rectangle_fit: plane must be finite with a unit normal");
    return r;
  }
  for (size_t i = 0; i < points.size(); ++i)
    if (!points[i].allFinite()) {
      r.status = InvalidArgument("rectangle_fit: point " + std::to_string(i) + " is not finite");
      return r;
    }
  if (points.size() < 3) {
    r.status = FailedPrecondition("rectangle_fit: " + std::to_string(points.size()) +
                                  " points, need at least 3");
    return r;
  }
  r.num_points = static_cast<int>(points.size());
  const Eigen::Vector3d n = plane.normal;

  // In-plane basis: e1 = x_reference projected into the plane (any perpendicular if it is
  // along the normal), e2 = n x e1. Origin: the projected centroid (keeps the 2D values small).
  Eigen::Vector3d e1 = params.x_reference - params.x_reference.dot(n) * n;
  if (e1.norm() < 1e-6) e1 = n.unitOrthogonal();
  e1.normalize();
  const Eigen::Vector3d e2 = n.cross(e1);
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& p : points) origin += p;
  origin /= static_cast<double>(points.size());
  origin -= plane.Distance(origin) * n;
  std::vector<Vec2> q(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d t = points[i] - origin;
    q[i] = {t.dot(e1), t.dot(e2)};
  }

  const std::vector<Vec2> hull = ConvexHull(q);
  r.num_hull_vertices = static_cast<int>(hull.size());
  if (hull.size() < 3) {
    r.status = FailedPrecondition("rectangle_fit: the projected points are collinear");
    return r;
  }

  // Candidate directions: the hull edges (exact for the minimum-area rectangle).
  std::vector<double> su, sv;
  Vec2 best_u(1, 0);
  Eigen::Vector4d best_e;
  double best_area = std::numeric_limits<double>::infinity();
  auto consider = [&](const Vec2& u, const std::vector<Vec2>& set, double trim) {
    const Eigen::Vector4d e = Extents(set, u, trim, su, sv);
    if (Area(e) < best_area) {
      best_area = Area(e);
      best_u = u;
      best_e = e;
    }
  };
  auto calipers = [&](const std::vector<Vec2>& h) {
    for (size_t i = 0; i < h.size(); ++i) {
      const Vec2 edge = h[(i + 1) % h.size()] - h[i];
      if (edge.norm() < 1e-12) continue;
      consider(edge.normalized(), h, 0.0);
    }
  };
  if (params.trim_fraction <= 0) {
    calipers(hull);
  } else {
    // Robust, three steps. (1) Approximate angle: trimmed area over [0, 90) deg (a rectangle
    // repeats every 90 deg) on a strided subset, 2 deg steps, then 0.25 deg within +-2 deg,
    // then 0.05 deg within +-0.25 deg (73 evaluations; a 0.5 deg sweep took 201 and was 4 %
    // of the detection's CPU). Trimming hides the corners, so this minimum is flat to about
    // +-1 deg, and step (3) sets the angle anyway. (2) Drop the points more
    // than 5 % of the longer side beyond that rectangle (the stray ones). (3) Exact calipers on
    // the hull of the rest give the angle; the extents are the trimmed ones along it.
    std::vector<Vec2> sub;
    const size_t stride =
        std::max<size_t>(1, q.size() / static_cast<size_t>(params.max_orientation_points));
    for (size_t i = 0; i < q.size(); i += stride) sub.push_back(q[i]);
    constexpr double kDeg = M_PI / 180.0;
    double best_angle = 0;
    auto sweep = [&](double from, double to, double step) {
      const int steps = static_cast<int>(std::lround((to - from) / step));
      for (int k = 0; k <= steps; ++k) {
        const double a = from + k * step, before = best_area;
        consider({std::cos(a * kDeg), std::sin(a * kDeg)}, sub, params.trim_fraction);
        if (best_area < before) best_angle = a;
      }
    };
    sweep(0.0, 88.0, 2.0);
    sweep(best_angle - 2.0, best_angle + 2.0, 0.25);
    sweep(best_angle - 0.25, best_angle + 0.25, 0.05);
    const Eigen::Vector4d e = Extents(q, best_u, params.trim_fraction, su, sv);
    const double margin = 0.05 * std::max(e(1) - e(0), e(3) - e(2));
    const Vec2 v(-best_u.y(), best_u.x());
    std::vector<Vec2> kept;
    kept.reserve(q.size());
    for (const Vec2& p : q) {
      const double pu = p.dot(best_u), pv = p.dot(v);
      if (pu >= e(0) - margin && pu <= e(1) + margin && pv >= e(2) - margin && pv <= e(3) + margin)
        kept.push_back(p);
    }
    const std::vector<Vec2> kept_hull = ConvexHull(kept);
    if (kept_hull.size() >= 3) {
      best_area = std::numeric_limits<double>::infinity();
      calipers(kept_hull);
    }
    best_e = Extents(kept.size() >= 3 ? kept : q, best_u, params.trim_fraction, su, sv);
  }

  // Rectangle axes in 3D; pick the horizontal-most as x, sign it along x_reference.
  const Vec2 best_v(-best_u.y(), best_u.x());
  Eigen::Vector3d a_u = best_u.x() * e1 + best_u.y() * e2;
  Eigen::Vector3d a_v = best_v.x() * e1 + best_v.y() * e2;
  double len_u = best_e(1) - best_e(0), len_v = best_e(3) - best_e(2);
  const Vec2 c2(0.5 * (best_e(0) + best_e(1)), 0.5 * (best_e(2) + best_e(3)));
  r.center = origin + c2.x() * a_u + c2.y() * a_v;
  const Eigen::Vector3d up = params.up.normalized();
  if (std::abs(a_v.dot(up)) < std::abs(a_u.dot(up))) {
    std::swap(a_u, a_v);
    std::swap(len_u, len_v);
  }
  if (a_u.dot(params.x_reference) < 0) a_u = -a_u;
  r.x_axis = a_u;
  r.y_axis = n.cross(a_u);
  r.normal = n;
  r.width = len_u;
  r.height = len_v;
  if (!(r.width > 1e-6 && r.height > 1e-6)) {
    r.status = FailedPrecondition("rectangle_fit: degenerate rectangle (a side < 1e-6 m)");
    return r;
  }

  // Coverage: occupied share of a cell grid over the rectangle (cells at least 1 per side).
  const int nx = std::max(1, static_cast<int>(std::ceil(r.width / params.coverage_cell_m)));
  const int ny = std::max(1, static_cast<int>(std::ceil(r.height / params.coverage_cell_m)));
  if (static_cast<long long>(nx) * ny > 100'000'000LL) {
    r.status = FailedPrecondition(
        "rectangle_fit: coverage grid too large; raise "
        "rectangle_fit.coverage_cell_m");
    return r;
  }
  std::vector<uint8_t> occupied(static_cast<size_t>(nx) * static_cast<size_t>(ny), 0);
  const Eigen::Vector3d corner = r.center - 0.5 * r.width * r.x_axis - 0.5 * r.height * r.y_axis;
  for (const auto& p : points) {
    const Eigen::Vector3d t = p - corner;
    const int ix = FloorOrNegative(t.dot(r.x_axis) / r.width * nx);
    const int iy = FloorOrNegative(t.dot(r.y_axis) / r.height * ny);
    if (ix < 0 || iy < 0 || ix > nx || iy > ny) continue;  // trimmed away
    occupied[static_cast<size_t>(std::min(iy, ny - 1)) * nx + std::min(ix, nx - 1)] = 1;
  }
  size_t count = 0;
  for (uint8_t o : occupied) count += o;
  r.coverage = static_cast<double>(count) / static_cast<double>(occupied.size());
  r.status = Status::Ok();
  return r;
}

}  // namespace stevedore
