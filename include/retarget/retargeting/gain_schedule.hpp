#pragma once
// GainSchedule: per-phase weights of link groups, blended by a minimum-jerk profile when the
// host switches phase (design.md §2.5). E.g. standing: the whole body is retargeted; walking: the
// upper body only, the legs left to the walking controller (their weight blended to 0, so the
// step stops driving them, without a jump in what it asks of the other links).
//
// Each mapped link belongs to at most one group; a phase gives each group a scale (groups it
// does not name keep 1), and the weight the step uses is w_i = w_i(link map) · scale(group_i).
// On switchTo(), every scale moves from its current value to the new phase's along
// s(τ) = s₀ + (s₁ − s₀)(10τ³ − 15τ⁴ + 6τ⁵), τ = t / blendTime: zero rate and zero acceleration at
// both ends (a switch in the middle of a blend starts from the current values).
//
// Set-up (groups, phases) may throw; switchTo() and apply() are noexcept and allocate nothing.

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

class GainSchedule {
 public:
  /// The link map the retargeter was built from (its weights are the ones scaled), and the
  /// blend time in seconds (> 0).
  explicit GainSchedule(const LinkMap& map, double blendTime = 0.5) : blendTime_(blendTime) {
    if (!(blendTime > 0.0) || !std::isfinite(blendTime))
      throw Error("GainSchedule: blendTime must be finite and > 0 s");
    for (const MappedLink& link : map.links) {
      names_.push_back(link.robotLink);
      base_.push_back(link.weight);
    }
    group_.assign(names_.size(), -1);
    current_.assign(names_.size(), 1.0);
    from_ = current_;
    to_ = current_;
    phases_.emplace_back("initial", std::vector<double>());  // every group at 1
  }

  /// A named group of mapped robot links. Throws on an unknown link, a link already in a group
  /// or an empty group.
  int addGroup(const std::string& name, const std::vector<std::string>& robotLinks) {
    if (robotLinks.empty()) throw Error("GainSchedule: group '" + name + "' has no link");
    for (const std::string& g : groups_)
      if (g == name) throw Error("GainSchedule: group '" + name + "' is defined twice");
    const int index = static_cast<int>(groups_.size());
    for (const std::string& link : robotLinks) {
      const auto it = std::find(names_.begin(), names_.end(), link);
      if (it == names_.end())
        throw Error("GainSchedule: group '" + name + "': '" + link + "' is not a mapped link");
      int& g = group_[static_cast<std::size_t>(it - names_.begin())];
      if (g >= 0)
        throw Error("GainSchedule: group '" + name + "': '" + link + "' is already in group '" +
                    groups_[static_cast<std::size_t>(g)] + "'");
      g = index;
    }
    groups_.push_back(name);
    for (auto& [phase, scales] : phases_) scales.push_back(1.0);
    return index;
  }

  /// A named phase: a scale (finite, ≥ 0) per group; groups not named keep 1. Returns its index.
  int addPhase(const std::string& name, const std::map<std::string, double>& groupScales) {
    for (const auto& p : phases_)
      if (p.first == name) throw Error("GainSchedule: phase '" + name + "' is defined twice");
    std::vector<double> scales(groups_.size(), 1.0);
    for (const auto& [group, value] : groupScales) {
      const auto it = std::find(groups_.begin(), groups_.end(), group);
      if (it == groups_.end())
        throw Error("GainSchedule: phase '" + name + "': no group named '" + group + "'");
      if (!(value >= 0.0) || !std::isfinite(value))
        throw Error("GainSchedule: phase '" + name + "', group '" + group +
                    "': the scale must be finite and ≥ 0");
      scales[static_cast<std::size_t>(it - groups_.begin())] = value;
    }
    phases_.emplace_back(name, std::move(scales));
    return static_cast<int>(phases_.size()) - 1;
  }

  int phaseIndex(const std::string& name) const {
    for (std::size_t i = 0; i < phases_.size(); ++i)
      if (phases_[i].first == name) return static_cast<int>(i);
    throw Error("GainSchedule: no phase named '" + name + "'");
  }

  /// Starts blending to `phase` from the current scales. False for an unknown index.
  bool switchTo(int phase) noexcept {
    if (phase < 0 || phase >= static_cast<int>(phases_.size())) return false;
    phase_ = phase;
    from_ = current_;  // same size: no allocation
    const std::vector<double>& scales = phases_[static_cast<std::size_t>(phase)].second;
    for (std::size_t i = 0; i < to_.size(); ++i)
      to_[i] = group_[i] >= 0 ? scales[static_cast<std::size_t>(group_[i])] : 1.0;
    elapsed_ = 0.0;
    blending_ = true;
    return true;
  }

  /// Advances the blend by dt (ignored unless finite and > 0) and writes every link's weight
  /// into the retargeter (anything with setLinkWeight(int, double)).
  template <class Retargeter>
  void apply(Retargeter& retargeter, double dt) noexcept {
    if (blending_ && dt > 0.0 && std::isfinite(dt)) {
      elapsed_ = std::min(elapsed_ + dt, blendTime_);
      const double tau = elapsed_ / blendTime_;
      const double s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
      for (std::size_t i = 0; i < current_.size(); ++i)
        current_[i] = from_[i] + (to_[i] - from_[i]) * s;
      if (elapsed_ >= blendTime_) {
        current_ = to_;
        blending_ = false;
      }
    }
    for (std::size_t i = 0; i < current_.size(); ++i)
      retargeter.setLinkWeight(static_cast<int>(i), base_[i] * current_[i]);
  }

  double scale(int link) const { return current_[static_cast<std::size_t>(link)]; }
  int phase() const { return phase_; }
  bool blending() const { return blending_; }
  double blendTime() const { return blendTime_; }

 private:
  double blendTime_;
  std::vector<std::string> names_, groups_;
  std::vector<double> base_, current_, from_, to_;
  std::vector<int> group_;  // per link: its group, or −1
  std::vector<std::pair<std::string, std::vector<double>>> phases_;
  int phase_ = 0;
  double elapsed_ = 0.0;
  bool blending_ = false;
};

}  // namespace retarget
