#pragma once
// A foot's sole rectangle for balance and contacts, guessed from what the model holds
// (docs/new_robot.md): frames level with the ground below the ankle (sites, fixed links; not the
// foot's own joint frame) as its corners, else the lowest points of the foot's collision shapes
// (in such a frame, or the foot's own), else
// the foot's inertia read as a uniform box, else a foot in proportion to the leg. Each guess
// says where it came from, so that the written mapping can say how far to trust it.
// Set-up code: allocates, never called per tick.

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "retarget/init_map/robot_layout.hpp"

namespace retarget {

struct SoleGuess {
  enum class Source {
    Corners,     // three or more level frames at the bottom of the foot span the sole
    Collision,   // the lowest points of the foot's collision shapes (boxes, spheres, cylinders,
                 // capsules, meshes)
    LevelFrame,  // one level frame at the bottom (a sole frame); size in proportion to the leg
    Inertia,     // the foot's inertia read as a uniform box
    Proportion,  // nothing to go by: a foot in proportion to the leg, below the ankle
  };
  int frame = -1;  // the frame the rectangle is given in
  double length = 0, width = 0;
  Vector3 offset = Vector3::Zero();  // the sole's centre in that frame
  Source source = Source::Proportion;
};

inline const char* toString(SoleGuess::Source source) {
  switch (source) {
    case SoleGuess::Source::Corners:
      return "the level frames at the bottom of the foot, as its corners";
    case SoleGuess::Source::Collision:
      return "the lowest points of the foot's collision shapes";
    case SoleGuess::Source::LevelFrame:
      return "the level frame at the bottom of the foot; the size in proportion to the leg";
    case SoleGuess::Source::Inertia:
      return "the foot's inertia read as a uniform box";
    case SoleGuess::Source::Proportion:
      return "proportion to the leg, below the ankle (the model says nothing of the sole)";
  }
  return "unknown";
}

namespace detail {

/// Points on a collision shape's surface, in its link frame: those near the ground outline what
/// touches it (a box's corners, a cylinder's end circles, spheres sampled evenly).
inline std::vector<Vector3> shapePoints(const CollisionShape& shape) {
  std::vector<Vector3> points;
  const auto add = [&](const Vector3& p) { points.push_back(shape.link_M_shape.act(p)); };
  const auto sphere = [&](const Vector3& centre, double r, double side) {
    // A Fibonacci lattice of 400 points; side ±1 keeps one hemisphere along z (a capsule's cap).
    for (int i = 0; i < 400; ++i) {
      const double z = 1 - (2 * i + 1) / 400.0, rho = std::sqrt(1 - z * z);
      const double a = i * kPi * (3 - std::sqrt(5.0));
      if (side * z >= 0 || side == 0)
        add(centre + r * Vector3(rho * std::cos(a), rho * std::sin(a), z));
    }
  };
  const auto circles = [&](double r, double h) {
    for (const double z : {-h, h})
      for (int i = 0; i < 64; ++i)
        add(Vector3(r * std::cos(2 * kPi * i / 64), r * std::sin(2 * kPi * i / 64), z));
  };
  const Vector3& s = shape.size;
  switch (shape.type) {
    case CollisionShape::Type::Box:
      for (int i = 0; i < 8; ++i)
        add(Vector3((i & 1 ? 1 : -1) * s.x(), (i & 2 ? 1 : -1) * s.y(), (i & 4 ? 1 : -1) * s.z()));
      break;
    case CollisionShape::Type::Sphere:
      sphere(Vector3::Zero(), s.x(), 0);
      break;
    case CollisionShape::Type::Cylinder:
      circles(s.x(), s.y());
      break;
    case CollisionShape::Type::Capsule:
      circles(s.x(), s.y());
      sphere(Vector3(0, 0, s.y()), s.x(), 1);
      sphere(Vector3(0, 0, -s.y()), s.x(), -1);
      break;
    case CollisionShape::Type::Mesh:
      for (const Vector3& v : shape.vertices) add(v);
      break;
  }
  return points;
}

struct ShapeSole {
  double length = 0, width = 0;
  Vector3 offset = Vector3::Zero();
};

/// The foot's sole from its collision shapes: the points within 3 mm of their lowest, their
/// bounding rectangle in `ref`'s x-y. None without shapes or when that rectangle is narrower
/// than 2 cm either way (a point or a line: a ball foot, a capsule's underside).
inline std::optional<ShapeSole> soleFromShapes(const Model& model, const Data& data, int foot,
                                               const Pose& ref) {
  std::vector<Vector3> points;
  for (int f = 0; f < model.frameCount(); ++f)
    if (model.frame(f).body == foot)
      for (const CollisionShape& shape : model.frame(f).collisions)
        for (const Vector3& p : shapePoints(shape))
          points.push_back(data.oMf[std::size_t(f)].act(p));
  if (points.empty()) return std::nullopt;
  double bottom = kInfinity;
  for (const Vector3& p : points) bottom = std::min(bottom, p.z());
  Vector3 lo = Vector3::Constant(kInfinity), hi = Vector3::Constant(-kInfinity);
  double z = 0;
  int n = 0;
  for (const Vector3& p : points)
    if (p.z() <= bottom + 0.003) {
      const Vector3 local = ref.inverse().act(p);
      lo = lo.cwiseMin(local);
      hi = hi.cwiseMax(local);
      z += local.z();
      ++n;
    }
  if (n < 3 || (hi - lo).head<2>().minCoeff() < 0.02) return std::nullopt;
  ShapeSole sole;
  sole.length = hi.x() - lo.x();
  sole.width = hi.y() - lo.y();
  sole.offset = Vector3(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), z / n);
  return sole;
}

}  // namespace detail

/// `posture`: the robot standing (the ideal N-pose: legs straight, feet level), so that
/// "level" and "bottom" mean what they mean on the ground. Needs the leg's foot (chain.end).
inline SoleGuess guessSole(const Model& model, const LimbChain& leg, const Eigen::VectorXd& posture,
                           const Vector3& forward) {
  SoleGuess sole;
  if (leg.end < 0) return sole;
  Data data(model);
  forwardKinematics(model, data, Pose::identity(), posture);
  updateFramePlacements(model, data);
  const int foot = leg.end;
  // The foot's own frame: the first frame of its body (the link the body starts with).
  int footFrame = -1;
  for (int f = 0; f < model.frameCount() && footFrame < 0; ++f)
    if (model.frame(f).body == foot) footFrame = f;
  const Pose& footPose = data.oMf[std::size_t(footFrame)];
  // A rectangle lies in its frame's x-y plane, its length along x: which of the foot frame's
  // axes is nearer the robot's forward.
  const bool footXForward =
      std::abs(footPose.R.col(0).dot(forward)) >= std::abs(footPose.R.col(1).dot(forward));
  // Typical human proportions: a foot a quarter of the leg long, 0.45 of that wide, the ankle
  // 0.09 of the leg above the sole and 0.17 of the foot behind its centre.
  const double length = 0.25 * leg.length, width = 0.45 * length;
  // Level frames (z within 10° of up) at the foot's bottom.
  std::vector<int> level;
  double bottom = kInfinity;
  // Not the body's own frame (its joint, the ankle), and below it.
  for (int f = 0; f < model.frameCount(); ++f)
    if (model.frame(f).body == foot && f != footFrame &&
        data.oMf[std::size_t(f)].R(2, 2) > std::cos(10 * kPi / 180) &&
        data.oMf[std::size_t(f)].p.z() < data.oMb[std::size_t(foot)].p.z() - 0.01)
      bottom = std::min(bottom, data.oMf[std::size_t(f)].p.z()), level.push_back(f);
  std::erase_if(level, [&](int f) { return data.oMf[std::size_t(f)].p.z() > bottom + 0.005; });
  if (!level.empty()) {
    // A frame named as a sole, if one is level at the bottom, is the one to give it in.
    int chosen = level.front();
    for (const int f : level)
      if (model.frame(f).name.find("sole") != std::string::npos) chosen = f;
    const Pose& ref = data.oMf[std::size_t(chosen)];
    Eigen::Vector2d lo(kInfinity, kInfinity), hi(-kInfinity, -kInfinity);
    for (const int f : level) {
      const Vector3 p = ref.inverse().act(data.oMf[std::size_t(f)].p);
      lo = lo.cwiseMin(p.head<2>());
      hi = hi.cwiseMax(p.head<2>());
    }
    sole.frame = chosen;
    const Eigen::Vector2d extent = hi - lo;
    if (level.size() >= 3 && extent.minCoeff() > 0.02) {
      sole.source = SoleGuess::Source::Corners;
      sole.length = extent.x();
      sole.width = extent.y();
      sole.offset = Vector3(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), 0.0);
    } else if (const auto shapes = detail::soleFromShapes(model, data, foot, ref)) {
      sole.source = SoleGuess::Source::Collision;
      sole.length = shapes->length;
      sole.width = shapes->width;
      sole.offset = shapes->offset;
    } else {
      sole.source = SoleGuess::Source::LevelFrame;
      // Length along the frame axis nearer the robot's forward.
      const bool xForward =
          std::abs(ref.R.col(0).dot(forward)) >= std::abs(ref.R.col(1).dot(forward));
      sole.length = xForward ? length : width;
      sole.width = xForward ? width : length;
    }
    return sole;
  }
  sole.frame = footFrame;
  // The collision shapes, in the foot's own frame when it stands level.
  if (footPose.R(2, 2) > std::cos(10 * kPi / 180))
    if (const auto shapes = detail::soleFromShapes(model, data, foot, footPose)) {
      sole.source = SoleGuess::Source::Collision;
      sole.length = shapes->length;
      sole.width = shapes->width;
      sole.offset = shapes->offset;
      return sole;
    }
  // The foot's inertia as a uniform box: sides from the principal moments, the sole its face
  // nearest the ground, about the centre of mass.
  const Frame& ff = model.frame(footFrame);
  const Inertial& in = model.body(foot).inertial;
  if (in.mass > 0) {
    const Eigen::SelfAdjointEigenSolver<Matrix3> eig(in.inertia);
    const Vector3 m = eig.eigenvalues();
    Vector3 side;
    for (int k = 0; k < 3; ++k) {
      const double sq = 6.0 * (m.sum() - 2.0 * m[k]) / in.mass;
      side[k] = sq > 0 ? std::sqrt(sq) : 0.0;
    }
    // In the foot frame: the box axes, and which is most vertical.
    const Matrix3 axes = ff.body_M_frame.R.transpose() * eig.eigenvectors();
    const Matrix3 world = footPose.R * axes;
    int up = 0, along = 0;
    for (int k = 1; k < 3; ++k)
      if (std::abs(world(2, k)) > std::abs(world(2, up))) up = k;
    along = up == 0 ? 1 : 0;
    for (int k = 0; k < 3; ++k)
      if (k != up && std::abs(world.col(k).dot(forward)) > std::abs(world.col(along).dot(forward)))
        along = k;
    const int across = 3 - up - along;
    const double boxLength = side[along], boxWidth = side[across];
    // Plausible as a foot: longer than wide, between a tenth and half the leg long.
    if (boxLength > boxWidth && boxLength > 0.1 * leg.length && boxLength < 0.5 * leg.length &&
        boxWidth > 0.02) {
      const Vector3 com = ff.body_M_frame.inverse().act(in.com);
      const Vector3 upAxis = axes.col(up) * (world(2, up) > 0 ? 1.0 : -1.0);
      sole.source = SoleGuess::Source::Inertia;
      sole.length = footXForward ? boxLength : boxWidth;
      sole.width = footXForward ? boxWidth : boxLength;
      sole.offset = com - 0.5 * side[up] * upAxis;
      return sole;
    }
  }
  // A foot in proportion to the leg, below and ahead of the ankle.
  sole.source = SoleGuess::Source::Proportion;
  sole.length = footXForward ? length : width;
  sole.width = footXForward ? width : length;
  const Vector3 down = footPose.R.transpose() * (-Vector3::UnitZ());
  const Vector3 ahead = footPose.R.transpose() * forward;
  sole.offset = 0.09 * leg.length * down + 0.17 * length * ahead;
  return sole;
}

}  // namespace retarget
