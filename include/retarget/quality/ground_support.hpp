#pragma once
// What holds a written posture up, measured from its geometry alone: the sole corners that are
// on the ground (within a height band of z = 0) and whether a point lies over them. Shares no
// code with the balance constraints (constraints/support_polygon.hpp builds a hull; this asks
// Carathéodory's question directly), so that the quality figures check those constraints
// instead of repeating them.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <vector>

#include "retarget/lie/so3.hpp"
#include "retarget/model/pose.hpp"

namespace retarget {

/// Height (m) under which a sole corner counts as on the ground.
inline constexpr double kGroundBand = 2e-3;

/// Whether p lies in the convex hull of `points` (edges included): by Carathéodory's theorem in
/// the plane, exactly when it lies in a triangle of three of them. A single point or collinear
/// points (a foot on a corner or an edge) span no area: p is over them only when it is on them,
/// which a centre of mass never is to round-off, so they hold nothing up. O(n³): for the few
/// corners of a robot's soles.
inline bool insideConvexHullOf(const std::vector<Eigen::Vector2d>& points,
                               const Eigen::Vector2d& p) {
  const auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                        const Eigen::Vector2d& c) {
    return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
  };
  const std::size_t n = points.size();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      for (std::size_t k = j + 1; k < n; ++k) {
        const Eigen::Vector2d &a = points[i], &b = points[j], &c = points[k];
        const double area = cross(a, b, c);
        if (area == 0.0) continue;  // collinear: no triangle
        const double u = cross(a, b, p), v = cross(b, c, p), w = cross(c, a, p);
        if (area > 0 ? (u >= 0 && v >= 0 && w >= 0) : (u <= 0 && v <= 0 && w <= 0)) return true;
      }
  return false;
}

/// Whether three of `points` span a triangle (a support with an area, not a point or an edge).
inline bool spansArea(const std::vector<Eigen::Vector2d>& points) {
  const std::size_t n = points.size();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      for (std::size_t k = j + 1; k < n; ++k) {
        const Eigen::Vector2d u = points[j] - points[i], v = points[k] - points[i];
        if (u.x() * v.y() - u.y() * v.x() != 0.0) return true;
      }
  return false;
}

/// A rectangular sole on a robot frame: its centre at `offset` in the frame, `length` along the
/// frame's x, `width` along its y (the mapping file's `feet:`).
struct SoleRectangle {
  int frame = -1;
  double length = 0, width = 0;
  Vector3 offset = Vector3::Zero();

  /// The four corners in the world, for the frame's world pose.
  std::array<Vector3, 4> corners(const Pose& world_M_frame) const {
    std::array<Vector3, 4> out;
    int c = 0;
    for (const double x : {-0.5, 0.5})
      for (const double y : {-0.5, 0.5})
        out[static_cast<std::size_t>(c++)] =
            world_M_frame.act(offset + Vector3(x * length, y * width, 0.0));
    return out;
  }
};

}  // namespace retarget
