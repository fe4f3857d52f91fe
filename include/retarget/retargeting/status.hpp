#pragma once
// What a tick of the Retargeter reports.

#include <cstdint>

namespace retarget {

enum class Status : std::uint8_t {
  Ok,
  ConstraintsInfeasible,  // the constraints' rows cannot all hold: bounds kept, rows relaxed
  IterationLimit,         // QP stopped at its iteration bound, even with the rows relaxed: held
  InvalidTimeStep,        // dt not finite or ≤ 0: output held, velocities zero
  InvalidTarget,          // a target is not a finite rotation (or was never set): output held
  SolverFailure,          // the QP failed (should not happen with a regularised cost): held
  InvalidConstraints,     // a constraint's row count changed after set-up (a foot added): held
};

inline const char* toString(Status status) {
  switch (status) {
    case Status::Ok:
      return "ok";
    case Status::ConstraintsInfeasible:
      return "constraints infeasible (rows relaxed, limits held)";
    case Status::IterationLimit:
      return "QP iteration limit";
    case Status::InvalidTimeStep:
      return "invalid time step";
    case Status::InvalidTarget:
      return "invalid target";
    case Status::SolverFailure:
      return "QP solver failure";
    case Status::InvalidConstraints:
      return "constraint rows changed after set-up";
  }
  return "unknown";
}

/// A status after which the output was not advanced by a solve (bad input or a failed QP), so
/// that an iteration over steps (initialise, settle) must stop.
inline bool isFailure(Status s) {
  return s == Status::InvalidTarget || s == Status::InvalidTimeStep || s == Status::SolverFailure ||
         s == Status::InvalidConstraints;
}

}  // namespace retarget
