#pragma once
// The joint trajectory file that `retarget run` writes: a header row (time, the floating base's
// position and scalar-first quaternion, then the independent joints in the model's order) and
// one row per output frame. Numbers are written in the shortest form that reads back as the
// same double (std::to_chars), so a value on its limit is on it in the file too, and each joint
// is clamped to the model's limits as written: a strict check of the file with zero slack holds.
// The reader takes such a file back for any tool that checks or replays it; errors name the
// file, the line and the column.

#include <Eigen/Core>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <ostream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/io/detail/read_file.hpp"
#include "retarget/model/model.hpp"
#include "retarget/model/pose.hpp"

namespace retarget {

/// Appends v in its shortest round-trip form ("nan" and "inf" are never written by the writer
/// below: it refuses non-finite values).
inline void appendShortest(std::string& out, double v) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  out.append(buffer, ec == std::errc() ? end : buffer);
}

class JointCsvWriter {
 public:
  /// Writes the header at once.
  JointCsvWriter(std::ostream& out, const Model& model) : out_(out), model_(model) {
    line_ = "time";
    if (model.floatingBase()) line_ += ",base_x,base_y,base_z,base_qw,base_qx,base_qy,base_qz";
    for (const Variable& v : model.variables()) line_ += "," + v.name;
    line_ += '\n';
    out_ << line_;
  }

  /// The base orientation as the file holds it: the quaternion with w ≥ 0 (q and −q are one
  /// rotation; the sign is fixed so that files compare).
  static Quaternion baseQuaternion(const Matrix3& R) {
    Quaternion q(R);
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    return q;
  }

  /// One row; the joints clamped to the model's limits, the base quaternion with w ≥ 0. Throws
  /// on a non-finite value or a joint vector of another size.
  void write(double time, const Pose& base, const Eigen::VectorXd& joints) {
    if (joints.size() != model_.variableCount())
      throw Error("joint CSV: " + std::to_string(joints.size()) + " joint values for " +
                  std::to_string(model_.variableCount()) + " joints");
    line_.clear();
    number(time);
    if (model_.floatingBase()) {
      const Quaternion q = baseQuaternion(base.R);
      for (const double v : {base.p.x(), base.p.y(), base.p.z(), q.w(), q.x(), q.y(), q.z()}) {
        line_ += ',';
        number(v);
      }
    }
    for (int i = 0; i < joints.size(); ++i) {
      const JointLimits& l = model_.variable(i).limits;
      line_ += ',';
      number(std::min(std::max(joints[i], l.lower), l.upper));
    }
    line_ += '\n';
    out_ << line_;
  }

 private:
  void number(double v) {
    if (!std::isfinite(v)) throw Error("joint CSV: a non-finite value in the output");
    appendShortest(line_, v);
  }

  std::ostream& out_;
  const Model& model_;
  std::string line_;  // reused: one allocation for the file, not one per row
};

/// A joint CSV read back: column names, and per row the time, the base (identity for a fixed
/// base) and the joint values in the header's order.
struct JointTrajectory {
  std::vector<std::string> joints;
  bool floatingBase = false;
  std::vector<double> time;
  std::vector<Pose> base;
  std::vector<Eigen::VectorXd> positions;

  int frameCount() const { return static_cast<int>(time.size()); }
};

/// Parses the text of a joint CSV; `file` names it in errors.
inline JointTrajectory parseJointCsv(const std::string& text, const std::string& file) {
  JointTrajectory t;
  std::size_t pos = 0;
  int line = 0;
  const auto nextLine = [&](std::string_view& out) {
    if (pos >= text.size()) return false;
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    out = std::string_view(text).substr(pos, end - pos);
    if (!out.empty() && out.back() == '\r') out.remove_suffix(1);
    pos = end + 1;
    ++line;
    return true;
  };
  const auto fail = [&](std::size_t column, const std::string& what) {
    throw Error(file + ":" + std::to_string(line) + ":" + std::to_string(column + 1) + ": " + what);
  };
  std::string_view row;
  if (!nextLine(row)) throw Error(file + ": empty joint CSV (no header)");
  std::vector<std::string> header;
  for (std::size_t start = 0;;) {
    const std::size_t comma = row.find(',', start);
    header.emplace_back(
        row.substr(start, comma == std::string_view::npos ? row.npos : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (header.empty() || header[0] != "time") fail(0, "the header's first column is not 'time'");
  static const char* const kBase[] = {"base_x",  "base_y",  "base_z", "base_qw",
                                      "base_qx", "base_qy", "base_qz"};
  t.floatingBase = header.size() >= 8 && header[1] == kBase[0];
  const std::size_t first = t.floatingBase ? 8 : 1;
  if (t.floatingBase)
    for (std::size_t k = 0; k < 7; ++k)
      if (header[1 + k] != kBase[k])
        fail(0, std::string("header column ") + std::to_string(2 + k) + " is '" + header[1 + k] +
                    "', expected '" + kBase[k] + "'");
  t.joints.assign(header.begin() + static_cast<std::ptrdiff_t>(first), header.end());
  std::vector<double> values(header.size());
  while (nextLine(row)) {
    if (row.empty() && pos >= text.size()) break;  // the final newline
    std::size_t column = 0;
    for (std::size_t k = 0; k < header.size(); ++k) {
      if (k > 0) {
        if (column >= row.size() || row[column] != ',')
          fail(column,
               std::to_string(k) + " values, the header has " + std::to_string(header.size()));
        ++column;
      }
      const char* begin = row.data() + column;
      const auto [end, ec] = std::from_chars(begin, row.data() + row.size(), values[k]);
      if (ec != std::errc() || !std::isfinite(values[k]))
        fail(column, "'" + header[k] + "' is not a finite number");
      column += static_cast<std::size_t>(end - begin);
    }
    if (column != row.size()) fail(column, "more values than the header's columns");
    t.time.push_back(values[0]);
    Pose base;
    if (t.floatingBase) {
      base.p = Vector3(values[1], values[2], values[3]);
      const Quaternion q(values[4], values[5], values[6], values[7]);
      if (std::abs(q.norm() - 1.0) > 1e-6) fail(0, "the base quaternion is not of unit norm");
      base.R = q.normalized().toRotationMatrix();
    }
    t.base.push_back(base);
    t.positions.push_back(Eigen::Map<const Eigen::VectorXd>(
        values.data() + first, static_cast<Eigen::Index>(header.size() - first)));
  }
  return t;
}

inline JointTrajectory readJointCsv(const std::string& path) {
  return parseJointCsv(detail::readTextFile(path), path);
}

/// The joint values of a trajectory in the model's variable order (a CSV's columns may come in
/// any order); throws naming the joint that the file lacks or the model does not have.
inline std::vector<Eigen::VectorXd> jointsInModelOrder(const JointTrajectory& t, const Model& model,
                                                       const std::string& file) {
  std::vector<int> column(static_cast<std::size_t>(model.variableCount()), -1);
  for (std::size_t c = 0; c < t.joints.size(); ++c) {
    const int v = model.findVariable(t.joints[c]);
    if (v < 0) throw Error(file + ": column '" + t.joints[c] + "' is no joint of the model");
    column[static_cast<std::size_t>(v)] = static_cast<int>(c);
  }
  for (int v = 0; v < model.variableCount(); ++v)
    if (column[static_cast<std::size_t>(v)] < 0)
      throw Error(file + ": no column for joint '" + model.variable(v).name + "'");
  std::vector<Eigen::VectorXd> out;
  out.reserve(t.positions.size());
  for (const Eigen::VectorXd& row : t.positions) {
    Eigen::VectorXd s(model.variableCount());
    for (int v = 0; v < model.variableCount(); ++v) s[v] = row[column[static_cast<std::size_t>(v)]];
    out.push_back(s);
  }
  return out;
}

}  // namespace retarget
