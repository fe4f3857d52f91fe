#pragma once
// Soles and the support polygon they make: what FootContact, CenterOfMassSupport and the
// offline loop's measurements share. A sole is a rectangle (length along its frame's x, width
// along y) centred `offset` from a URDF link's frame; the support polygon is the convex hull of
// the stance soles' corners in the ground plane (world x–y).
//
// A sole whose ankle cannot turn it about one of its axes (a leg with an ankle pitch and no
// roll, say) has that axis free: it may rest on an edge along that axis, and then only the
// edge's corners bear weight.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "retarget/core/error.hpp"
#include "retarget/model/data.hpp"

namespace retarget {

/// The axis a sole may turn about while it bears weight: none (held flat), its x axis (roll:
/// it rests on a long edge) or its y axis (pitch: on a short edge, toe or heel).
enum class SoleFreeAxis { None, Roll, Pitch };

struct Sole {
  // m: a corner this close to the sole's lowest one bears weight with it (the band the
  // measurements count as down)
  static constexpr double kResting = 0.002;

  int frame = 0;
  double length = 0, width = 0;
  Vector3 offset = Vector3::Zero();  // the sole's centre in the frame
  SoleFreeAxis free = SoleFreeAxis::None;

  /// A sole on frame `frame` (named `frameName` in messages); throws naming `owner` on a bad
  /// size or offset.
  static Sole make(int frame, const std::string& frameName, double length, double width,
                   const Vector3& offset, const std::string& owner) {
    if (!(length > 0.0) || !(width > 0.0) || !std::isfinite(length) || !std::isfinite(width))
      throw Error(owner + ": foot '" + frameName + "': size must be finite and > 0");
    if (!offset.allFinite()) throw Error(owner + ": foot '" + frameName + "': offset not finite");
    return {frame, length, width, offset};
  }

  /// World pose of the sole's centre (needs forward kinematics in `data`).
  Pose pose(const Model& model, const Data& data) const {
    const Frame& f = model.frame(frame);
    Pose sole = data.oMb[f.body] * f.body_M_frame;
    sole.p += sole.R * offset;
    return sole;
  }

  /// Corner c ∈ {0, 1, 2, 3} of the sole at `pose`, as a vector from the centre (world axes).
  Vector3 cornerOffset(const Pose& pose, int c) const {
    return pose.R * Vector3((c & 1 ? 0.5 : -0.5) * length, (c & 2 ? 0.5 : -0.5) * width, 0.0);
  }
  Vector3 corner(const Pose& pose, int c) const { return pose.p + cornerOffset(pose, c); }
  /// Height (world z) of the sole's lowest corner at `pose`.
  double lowestCorner(const Pose& pose) const {
    double lowest = corner(pose, 0).z();
    for (int c = 1; c < 4; ++c) lowest = std::min(lowest, corner(pose, c).z());
    return lowest;
  }

  /// The corners (ground plane) that bear weight at `pose`, into out[0, 4); returns their
  /// count. A flat-held sole bears on all four; one with a free axis on those within kResting
  /// of its lowest corner (an edge, or all four when it is level).
  int restingCorners(const Pose& pose, Eigen::Vector2d* out) const {
    const double lowest = free == SoleFreeAxis::None ? 0.0 : lowestCorner(pose);
    int n = 0;
    for (int c = 0; c < 4; ++c) {
      const Vector3 q = corner(pose, c);
      if (free == SoleFreeAxis::None || q.z() <= lowest + kResting) out[n++] = q.head<2>();
    }
    return n;
  }

  /// Whether the sole rests on the ground at `pose` (its weight-bearing corners within
  /// `tolerance` of z = 0): all four corners, or for a sole with a free axis the two of an edge
  /// along it.
  bool rests(const Pose& pose, double tolerance) const {
    bool down[4];
    for (int c = 0; c < 4; ++c) down[c] = corner(pose, c).z() < tolerance;
    switch (free) {
      case SoleFreeAxis::Roll:  // a long edge: corners of one y side (bit 1)
        return (down[0] && down[1]) || (down[2] && down[3]);
      case SoleFreeAxis::Pitch:  // a short edge: corners of one x side (bit 0)
        return (down[0] && down[2]) || (down[1] && down[3]);
      default:
        return down[0] && down[1] && down[2] && down[3];
    }
  }
};

/// Convex hull of points[0, n) by Andrew's monotone chain: the vertices counter-clockwise, no
/// collinear ones, into hull (room for n + 1); returns their count (0 for fewer than 3 points).
/// Sorts `points` in place; allocates nothing.
inline int convexHull(Eigen::Vector2d* points, int n, Eigen::Vector2d* hull) noexcept {
  if (n < 3) return 0;
  std::sort(points, points + n, [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  int k = 0;
  for (int i = 0; i < n; ++i) {  // lower hull
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (int i = n - 2, lower = k + 1; i >= 0; --i) {  // upper hull
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  return k - 1;  // the last point repeats the first
}

/// Outward unit normal n and offset d of hull edge e (n·p ≤ d inside); false for an edge too
/// short to have a direction.
inline bool hullEdge(const Eigen::Vector2d* hull, int size, int e, Eigen::Vector2d& n,
                     double& d) noexcept {
  const Eigen::Vector2d edge = hull[(e + 1) % size] - hull[e];
  const double length = edge.norm();
  if (length <= 1e-12) return false;
  n = Eigen::Vector2d(edge.y() / length, -edge.x() / length);
  d = n.dot(hull[e]);
  return true;
}

/// Whether p lies inside (or on) the hull of convexHull(); false for fewer than 3 vertices.
inline bool insideHull(const Eigen::Vector2d* hull, int size, const Eigen::Vector2d& p) noexcept {
  if (size < 3) return false;
  Eigen::Vector2d n;
  double d;
  for (int e = 0; e < size; ++e)
    if (hullEdge(hull, size, e, n, d) && n.dot(p) > d + 1e-12) return false;
  return true;
}

/// Distance from p to the nearest edge line of the hull: > 0 inside, < 0 outside (for a convex
/// hull, the depth inside; outside, a lower bound of minus the distance); −∞ for fewer than 3
/// vertices (no support).
inline double hullClearance(const Eigen::Vector2d* hull, int size,
                            const Eigen::Vector2d& p) noexcept {
  double clearance =
      size < 3 ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
  Eigen::Vector2d n;
  double d;
  for (int e = 0; e < size; ++e)
    if (hullEdge(hull, size, e, n, d)) clearance = std::min(clearance, d - n.dot(p));
  return clearance;
}

}  // namespace retarget
