// Front returns on synthetic sweeps: film in front of a face seen obliquely and over the gap
// between two faces is taken out; faces, convex edges, depth edges and a strap are not.
#include "vision/detect/front_returns.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <vector>

namespace stevedore {
namespace {

constexpr int kRows = 200, kCols = 200;
constexpr double kStep = 0.0833 * M_PI / 180;  // LMS4000 beam step, also the sweep step here

/// The beam of cell (row, col): scan angle from the column, tilt from the row.
Eigen::Vector3d Beam(int row, int col) {
  const double theta = (col - kCols / 2) * kStep, phi = (row - kRows / 2) * kStep;
  return Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitY()) *
         Eigen::Vector3d(std::cos(theta), std::sin(theta), 0);
}

/// Range of the surface along the beam of a cell (infinity: nothing), and whether the cell is
/// a film return (then its range is film_range).
struct Cell {
  double range = INFINITY;
  bool film = false;
};

/// An organised scan of kRows x kCols from `surface`, with 0.8 mm Gaussian range noise.
Scan Sweep(const std::function<Cell(int, int, const Eigen::Vector3d&)>& surface,
           std::vector<uint8_t>* film = nullptr) {
  Scan scan = Scan::Organised(kRows, kCols);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.0008);
  if (film) film->assign(scan.size(), 0);
  for (int row = 0; row < kRows; ++row)
    for (int col = 0; col < kCols; ++col) {
      const Eigen::Vector3d d = Beam(row, col);
      const Cell c = surface(row, col, d);
      if (!std::isfinite(c.range)) continue;
      const size_t i = static_cast<size_t>(row) * kCols + col;
      const Eigen::Vector3f p = ((c.range + noise(rng)) * d).cast<float>();
      (*scan.points)[i] = pcl::PointXYZ(p.x(), p.y(), p.z());
      scan.status[i] = ReturnStatus::kValid;
      if (film) (*film)[i] = c.film;
    }
  return scan;
}

/// Range to the plane n . p = offset along beam d.
double ToPlane(const Eigen::Vector3d& n, double offset, const Eigen::Vector3d& d) {
  return offset / n.dot(d);
}

struct Counts {
  size_t film = 0, film_removed = 0, other = 0, other_removed = 0;
};

Counts Count(const Scan& scan, const std::vector<uint8_t>& film, const FrontReturnResult& r) {
  std::vector<uint8_t> removed(scan.size(), 0);
  for (uint32_t i : r.cells) removed[i] = 1;
  Counts c;
  for (size_t i = 0; i < scan.size(); ++i) {
    if (!scan.IsValid(i)) continue;
    (film[i] ? c.film : c.other) += 1;
    (film[i] ? c.film_removed : c.other_removed) += removed[i];
  }
  return c;
}

// A face 2 m away turned 35 deg (the range changes by ~1.5 mm per cell), wrapped in film 5 mm
// in front of it that returns 45 % of the beams.
TEST(FrontReturns, FilmOnAnObliqueFaceIsTakenOut) {
  const Eigen::Vector3d n =
      Eigen::AngleAxisd(35 * M_PI / 180, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(-1, 0, 0);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<uint8_t> film;
  const Scan scan = Sweep(
      [&](int, int, const Eigen::Vector3d& d) {
        const bool f = u(rng) < 0.45;
        return Cell{ToPlane(n, -2.0 + (f ? 0.005 : 0.0), d), f};
      },
      &film);
  const FrontReturnResult r = FindFrontReturns(scan);
  ASSERT_TRUE(r.status.ok());
  const Counts c = Count(scan, film, r);
  EXPECT_GT(c.film_removed, 0.93 * c.film) << c.film_removed << " of " << c.film;
  EXPECT_LT(c.other_removed, 0.005 * c.other) << c.other_removed << " of " << c.other;
}

// Two faces side by side with a 15 mm gap between them, deep behind; film 6 mm in front of both
// spans the gap. The film over the gap goes as well: along the gap the beams that pass the
// film return from deep.
TEST(FrontReturns, FilmOverAGapIsTakenOut) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<uint8_t> film;
  const Eigen::Vector3d n(-1, 0, 0);
  const Scan scan = Sweep(
      [&](int, int, const Eigen::Vector3d& d) {
        const double face = ToPlane(n, -2.0, d);
        const double y = face * d.y();
        const bool gap = std::abs(y) < 0.0075;
        const bool f = u(rng) < 0.4;
        if (f) return Cell{ToPlane(n, -1.994, d), true};
        return Cell{gap ? ToPlane(n, -2.5, d) : face, false};
      },
      &film);
  const FrontReturnResult r = FindFrontReturns(scan);
  const Counts c = Count(scan, film, r);
  EXPECT_GT(c.film_removed, 0.93 * c.film) << c.film_removed << " of " << c.film;
  EXPECT_LT(c.other_removed, 0.005 * c.other) << c.other_removed << " of " << c.other;
}

// No film: a face with a rounded convex vertical edge to a side face (a carton's corner edge
// seen at 30 deg), a depth step of 10 mm between two faces, and a strap 1 cm wide standing 8 mm
// proud across a face. None of them is a peak in every direction.
TEST(FrontReturns, SurfacesAreKept) {
  std::vector<uint8_t> none;
  const Eigen::Vector3d front =
      Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(-1, 0, 0);
  const Eigen::Vector3d side =
      Eigen::AngleAxisd(-60 * M_PI / 180, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(-1, 0, 0);
  const Scan scan = Sweep(
      [&](int row, int col, const Eigen::Vector3d& d) {
        if (row < kRows / 3) {  // convex edge: the nearer of the two planes (a box's outside)
          return Cell{std::max(ToPlane(front, -2.0, d), ToPlane(side, -2.0, d)), false};
        }
        if (row < 2 * kRows / 3) {  // depth step at the middle column
          return Cell{ToPlane(Eigen::Vector3d(-1, 0, 0), col < kCols / 2 ? -2.0 : -2.01, d), false};
        }
        const bool strap = std::abs(row - 5 * kRows / 6) <= 1;  // ~9 mm wide at 2 m
        return Cell{ToPlane(Eigen::Vector3d(-1, 0, 0), strap ? -1.992 : -2.0, d), false};
      },
      &none);
  const FrontReturnResult r = FindFrontReturns(scan);
  EXPECT_LT(r.cells.size(), 0.001 * scan.CountValid()) << r.cells.size() << " removed";
}

TEST(FrontReturns, OnlyOrganisedScansAndValidParameters) {
  EXPECT_TRUE(FindFrontReturns(Scan::Unorganised(100)).cells.empty());
  FrontReturnParams off;
  off.enabled = false;
  std::vector<uint8_t> film;
  const Scan scan = Sweep(
      [](int, int, const Eigen::Vector3d& d) {
        return Cell{ToPlane(Eigen::Vector3d(-1, 0, 0), (d.y() > 0) ? -1.99 : -2.0, d), false};
      },
      &film);
  EXPECT_TRUE(FindFrontReturns(scan, off).cells.empty());
  FrontReturnParams bad;
  bad.reach_cells = 0;
  const FrontReturnResult r = FindFrontReturns(scan, bad);
  EXPECT_FALSE(r.status.ok());
  EXPECT_NE(r.status.message().find("front_returns.reach_cells"), std::string::npos);
}

}  // namespace
}  // namespace stevedore
