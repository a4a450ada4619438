#include "softarm/plant/plant.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "cvode_integrator.hpp"
#include "ring_queue.hpp"
#include "softarm/kinematics.hpp"

namespace softarm::plant {
namespace {

constexpr int64_t kNever = std::numeric_limits<int64_t>::max();

// Contact switches at one instant beyond this mean the modes chatter (a
// grazing contact the event logic cannot resolve); fail loudly instead of
// looping.
constexpr int kMaxEventsAtOneTime = 64;

inline double seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

Eigen::VectorXd initialState(const PlantConfig& c) {
  const int n = c.n();
  Eigen::VectorXd y(2 * n);
  y << c.initial_q, c.initial_dq;
  return y;
}

size_t queueCapacity(int64_t latency_ns, int64_t period_ns, int64_t consumer_period_ns) {
  // Samples in flight during the latency plus those taken within one of the
  // consumer's periods, with slack.
  return static_cast<size_t>((latency_ns + consumer_period_ns) / std::max<int64_t>(period_ns, 1)) + 4;
}

MocapSample preparedSample(const MocapEmulator& mocap) {
  MocapSample sample;
  mocap.prepare(sample);
  return sample;
}

}  // namespace

struct Plant::Impl {
  Impl(const PlantConfig& c, uint64_t seed)
      : config(c),
        period_ns(std::llround(c.period * 1e9)),
        dynamics(c),
        mocap(c.mocap, c.n(), seed),
        contact_sensor(c.contact_sensor, seed),
        mocap_queue(queueCapacity(mocap.latencyNs(), mocap.periodNs(), period_ns),
                    preparedSample(mocap)),
        contact_queue(queueCapacity(contact_sensor.latencyNs(), contact_sensor.periodNs(), period_ns)),
        terminal(c.valves.tubing),
        terminal_pressures(c.initial_pressures) {
    const Eigen::VectorXd y0 = initialState(c);
    dynamics.initializeModes(y0.data());
    integrator = std::make_unique<CvodeIntegrator>(dynamics, c.integrator, 0.0, y0);
    events.reserve(256);
    truth.q.resize(c.n());
    truth.dq.resize(c.n());
    truth.pressures.resize(2 * c.n());
    truth.commands.resize(2 * c.n());
    takeSamples(0);
  }

  // Integrates to the stop time `t_ns`, handling every contact event on the way.
  void integrateTo(int64_t t_ns) {
    const double target = seconds(t_ns);
    int events_here = 0;
    double last_event_time = -1.0;
    while (advance(target) == CvodeIntegrator::Result::kRoot) {
      const double t = integrator->t();
      events_here = t == last_event_time ? events_here + 1 : 0;
      last_event_time = t;
      if (events_here > kMaxEventsAtOneTime) {
        throw std::runtime_error("plant: contact modes chatter at t = " + std::to_string(t) +
                                 " s (a grazing contact); reduce contact.damping or the tolerances");
      }
      event_count += static_cast<uint64_t>(
          dynamics.applyRoots(t, integrator->rootsFound(), events));
      integrator->restart();
      input_changed = false;  // a fresh history
    }
    now_ns = t_ns;
    outputs_ns = -1;
  }

  // One integrator advance toward `target`. A change of the held command puts
  // a kink in p(t) (dp/dt jumps; p, q, dq stay continuous) at a stop time: the
  // method carries its step size and BDF history across it, and the error test
  // sees the kink and cuts the step. At the default tolerances that is cheap
  // and accurate (a restart at every command would cost 3-4x at 1 kHz
  // commands); at tight ones (atol <= 1e-11, say) the cuts can run into
  // CVODE's limit of error-test failures per step before the step is small
  // enough. Then, and only then, the method is restarted where CVODE got to
  // (a fresh history and a first step from its own estimate) and the advance
  // retried: once, and only while a command change lies in the history (since
  // the last restart); any other failure is an error.
  CvodeIntegrator::Result advance(double target) {
    // input_changed: a kink lies in the method's history (since its last restart).
    const CvodeIntegrator::Result r = integrator->advance(target, input_changed);
    if (r != CvodeIntegrator::Result::kStepFailed) return r;
    input_changed = false;
    // The input enters f additively: df/dy is unchanged, and the restarted
    // method starts on the last Jacobian.
    integrator->restart(/*keep_jacobian=*/true);
    ++command_restarts;
    return integrator->advance(target);
  }

  // Geometry, tip pose and contact outputs at now_ns, once per stop.
  void refreshOutputs() {
    if (outputs_ns == now_ns) return;
    const double* y = integrator->y();
    computeSegmentGeometry(dynamics.model(), dynamics.data(),
                           Eigen::Map<const Eigen::VectorXd>(y, config.n()));
    const Data& d = dynamics.data();
    tip << d.p.col(config.n()), d.theta[config.n()];
    dynamics.contactOutputsAtGeometry(y, contact_outputs);
    outputs_ns = now_ns;
  }

  // Sensor samples due at t_ns == now_ns (a stop time).
  void takeSamples(int64_t t_ns) {
    if (t_ns != next_mocap_ns && t_ns != next_contact_ns) return;
    outputs_ns = -1;  // the mocap capture reads the geometry in data: make it current
    refreshOutputs();
    if (t_ns == next_mocap_ns) {
      MocapSample& slot = mocap_queue.back();
      if (mocap.capture(t_ns, dynamics.data(), slot)) mocap_queue.push();
      ++mocap_index;
      next_mocap_ns = mocap_index * mocap.periodNs();
    }
    if (t_ns == next_contact_ns) {
      contact_queue.back() = contact_sensor.sample(t_ns, contact_outputs.tip_force);
      contact_queue.push();
      ++contact_index;
      next_contact_ns = contact_index * contact_sensor.periodNs();
    }
  }

  PlantConfig config;
  int64_t period_ns;
  PlantDynamics dynamics;
  std::unique_ptr<CvodeIntegrator> integrator;
  MocapEmulator mocap;
  ContactSensorEmulator contact_sensor;
  RingQueue<MocapSample> mocap_queue;
  RingQueue<ContactSample> contact_queue;
  std::vector<ContactEvent> events;
  size_t events_read = 0;
  uint64_t event_count = 0;
  int64_t now_ns = 0;
  long command_restarts = 0;
  bool input_changed = false;  // the held command changed since the method's last restart
  int64_t mocap_index = 0, contact_index = 0;
  int64_t next_mocap_ns = 0, next_contact_ns = 0;
  ContactOutputs contact_outputs;  // at outputs_ns
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  int64_t outputs_ns = -1;
  PlantTruth truth;
  int64_t truth_ns = -1;  // time of the cached truth
  TerminalCoupling terminal;
  Eigen::VectorXd terminal_pressures;  // (2n) scratch of the mapped chamber pressures
};

Plant::Plant(const PlantConfig& config) : Plant(config, config.seed) {}

Plant::Plant(const PlantConfig& config, uint64_t seed)
    : impl_(std::make_unique<Impl>(config, seed)) {}

Plant::~Plant() = default;

const PlantConfig& Plant::config() const { return impl_->config; }
int Plant::n() const { return impl_->config.n(); }
int64_t Plant::periodNs() const { return impl_->period_ns; }
int64_t Plant::nowNs() const { return impl_->now_ns; }
const PlantDynamics& Plant::dynamics() const { return impl_->dynamics; }

void Plant::setCommand(const Eigen::Ref<const Eigen::VectorXd>& pressures) {
  Impl& s = *impl_;
  if (s.dynamics.setCommand(seconds(s.now_ns), pressures)) s.input_changed = true;
  s.truth_ns = -1;
}

TerminalRejection Plant::setTerminalPressures(const double* valve_pressures, int num_valves) {
  Impl& s = *impl_;
  if (s.config.valves.input != ValveInput::kTerminal) {
    throw std::logic_error("plant: setTerminalPressures needs plant.valves.input: terminal");
  }
  const TerminalRejection r = s.terminal.map(valve_pressures, num_valves, s.terminal_pressures);
  if (r == TerminalRejection::kNone) setCommand(s.terminal_pressures);
  return r;
}

void Plant::advanceTo(int64_t t_ns) {
  Impl& s = *impl_;
  if (t_ns < s.now_ns) {
    throw std::invalid_argument("plant: advanceTo(" + std::to_string(t_ns) +
                                " ns) is before the current time " + std::to_string(s.now_ns) +
                                " ns");
  }
  while (s.now_ns < t_ns) {
    const int64_t stop = std::min({t_ns, s.next_mocap_ns, s.next_contact_ns});
    s.integrateTo(stop);
    s.takeSamples(stop);
  }
  s.truth_ns = -1;
}

const PlantTruth& Plant::truth() {
  Impl& s = *impl_;
  if (s.truth_ns == s.now_ns) return s.truth;
  const int n = s.config.n();
  const double* y = s.integrator->y();
  PlantTruth& t = s.truth;
  t.t_ns = s.now_ns;
  t.q = Eigen::Map<const Eigen::VectorXd>(y, n);
  t.dq = Eigen::Map<const Eigen::VectorXd>(y + n, n);
  s.dynamics.pressuresAt(seconds(s.now_ns), t.pressures);
  t.commands = s.dynamics.command();
  s.refreshOutputs();
  t.tip = s.tip;
  t.contact_force = s.contact_outputs.total_force;
  t.tip_contact_force = s.contact_outputs.tip_force;
  t.in_contact = s.contact_outputs.in_contact;
  t.penetration = s.contact_outputs.penetration;
  s.truth_ns = s.now_ns;
  return t;
}

void Plant::prepare(MocapSample& sample) const { impl_->mocap.prepare(sample); }

int64_t Plant::nextMocapPublishNs() const {
  return impl_->mocap_queue.empty() ? kNever : impl_->mocap_queue.front().publish_ns;
}

bool Plant::popMocap(int64_t up_to_ns, MocapSample& out) {
  if (nextMocapPublishNs() > up_to_ns) return false;
  out = impl_->mocap_queue.front();  // same body count: no allocation once prepared
  impl_->mocap_queue.pop();
  return true;
}

int64_t Plant::nextContactPublishNs() const {
  return impl_->contact_queue.empty() ? kNever : impl_->contact_queue.front().publish_ns;
}

bool Plant::popContact(int64_t up_to_ns, ContactSample& out) {
  if (nextContactPublishNs() > up_to_ns) return false;
  out = impl_->contact_queue.front();
  impl_->contact_queue.pop();
  return true;
}

bool Plant::popEvent(ContactEvent& out) {
  Impl& s = *impl_;
  if (s.events_read == s.events.size()) {
    s.events.clear();  // keeps the capacity
    s.events_read = 0;
    return false;
  }
  out = s.events[s.events_read++];
  return true;
}

PlantStats Plant::stats() const {
  const IntegratorStats i = impl_->integrator->totals();
  PlantStats s;
  s.steps = i.steps;
  s.rhs_evaluations = i.rhs_evaluations;
  s.jacobian_evaluations = i.jacobian_evaluations;
  s.root_evaluations = i.root_evaluations;
  s.error_test_failures = i.error_test_failures;
  s.newton_iterations = i.newton_iterations;
  s.linear_setups = i.linear_setups;
  s.restarts = i.restarts;
  s.command_restarts = impl_->command_restarts;
  s.contact_events = impl_->event_count;
  s.mocap_captured = impl_->mocap.captured();
  s.mocap_dropped = impl_->mocap.dropped();
  s.mocap_occluded = impl_->mocap.occluded();
  return s;
}

}  // namespace softarm::plant
