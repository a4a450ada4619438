// The plant coupled to a valve terminal (plant.valves.input: terminal, SPEC
// 11): the terminal (its emulator) regulates each valve's outlet pressure and
// publishes them (terminal_pressures_t, valve k's outlet at index k); chamber
// j of the arm is fed by valve tubing[j] (plant.valves.tubing). The plant
// takes these as its chamber pressures as given — no lag of its own, the
// terminal is the one valve model — held until the next message.
//
// A message is applied whole or not at all: it must carry every valve the
// tubing names (num_valves > max(tubing)) and be finite everywhere (a NaN on
// any valve means a broken publisher, not a pressure).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace softarm::plant {

enum class TerminalRejection { kNone, kTooFewValves, kNonFinite };
const char* toString(TerminalRejection r);  // "ok", "too_few_valves", "non_finite"

class TerminalCoupling {
 public:
  // tubing: chamber j <- valve tubing[j] (validated by the config: distinct, >= 0).
  explicit TerminalCoupling(std::vector<int> tubing);

  int chambers() const { return static_cast<int>(tubing_.size()); }
  int valvesNeeded() const { return valves_needed_; }  // max(tubing) + 1

  // chambers[j] = valve_pressures[tubing[j]] when the message is acceptable
  // (kNone); otherwise `chambers` is left as it was. Never allocates.
  TerminalRejection map(const double* valve_pressures, int num_valves,
                        Eigen::Ref<Eigen::VectorXd> chambers) const;

 private:
  std::vector<int> tubing_;
  int valves_needed_ = 0;
};

}  // namespace softarm::plant
