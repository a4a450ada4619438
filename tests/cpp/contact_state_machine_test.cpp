// The contact state machine (Algorithm 1) driven by scripted tip positions
// and sensor forces; references checked against hand-computed values; the
// YAML of surfaces and contact.
#include "softarm/contact_state_machine.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "../../cpp/src/impedance_config.hpp"
#include "alloc_counter.hpp"
#include "softarm/model.hpp"

namespace {

using softarm::ContactConfig;
using softarm::ContactSource;
using softarm::ContactState;
using softarm::ContactStateMachine;
using softarm::Surface;
using V2 = Eigen::Vector2d;

const V2 kNoForce(0.0, 0.0);

// The surface y = 0, obstacle below (outward normal +y, tangent -x).
Surface floorLine() { return Surface::line(V2(0.0, 0.0), V2(1.0, 0.0)); }

ContactConfig floorConfig() {
  ContactConfig c;
  c.x0 = V2(0.2, 0.0);
  c.x_target = V2(0.6, 0.0);
  c.delta = 0.005;
  c.approach_delta = 0.003;
  c.epsilon = 0.005;
  c.contact_lost_time = 0.2;
  c.force_on = 0.05;
  c.force_off = 0.02;
  return c;
}

void expectV2(const V2& a, const V2& b, double tol = 1e-12) {
  EXPECT_NEAR(a.x(), b.x(), tol);
  EXPECT_NEAR(a.y(), b.y(), tol);
}

void expectTransition(const ContactStateMachine& m, size_t i, double t, ContactState from,
                      ContactState to, const char* reason) {
  const softarm::ContactTransition& tr = m.transition(i);
  EXPECT_DOUBLE_EQ(tr.time, t) << "transition " << i;
  EXPECT_EQ(tr.from, from) << "transition " << i;
  EXPECT_EQ(tr.to, to) << "transition " << i;
  EXPECT_STREQ(tr.reason, reason) << "transition " << i;
}

// Drives an EXPLORING machine: start, then one in-contact tick at x.
ContactStateMachine exploring(const ContactConfig& c, const Surface& s, const V2& x, double t) {
  ContactStateMachine m(c, s);
  m.start(0.0);
  m.update(t, x, V2(0.0, 0.1), true);
  EXPECT_EQ(m.state(), ContactState::kExploring);
  return m;
}

TEST(ContactStateMachine, IdleReferencesPullNowhere) {
  ContactStateMachine m(floorConfig(), floorLine());
  EXPECT_EQ(m.state(), ContactState::kIdle);
  EXPECT_EQ(m.transitionCount(), 0u);
  const auto& out = m.update(0.0, V2(0.3, 0.2), V2(0, 1.0), true);
  EXPECT_EQ(m.state(), ContactState::kIdle);  // contact alone does not start a task
  expectV2(out.x_d, V2(0.3, 0.2));
  expectV2(out.n_par, V2::Zero());
  expectV2(out.n_perp, V2::Zero());
  EXPECT_FALSE(out.exploring);
  EXPECT_TRUE(out.in_contact);
  EXPECT_STREQ(softarm::toString(ContactState::kIdle), "IDLE");
  EXPECT_STREQ(softarm::toString(ContactState::kApproaching), "APPROACHING");
  EXPECT_STREQ(softarm::toString(ContactState::kExploring), "EXPLORING");
  EXPECT_STREQ(softarm::toString(ContactState::kArrived), "ARRIVED");
  EXPECT_STREQ(softarm::toString(ContactState::kFault), "FAULT");
}

TEST(ContactStateMachine, ApproachThenContactWithForceHysteresis) {
  ContactStateMachine m(floorConfig(), floorLine());
  EXPECT_TRUE(m.start(0.5));
  EXPECT_EQ(m.state(), ContactState::kApproaching);
  expectTransition(m, 0, 0.5, ContactState::kIdle, ContactState::kApproaching, "task started");
  // Approaching: x_d = x0 pushed approach_delta along -n_perp(x0) = -y.
  auto out = m.update(0.6, V2(0.4, 0.1), kNoForce, true);
  expectV2(out.x_d, V2(0.2, -0.003));
  expectV2(out.n_par, V2::Zero());
  expectV2(out.n_perp, V2::Zero());
  EXPECT_FALSE(out.exploring);
  EXPECT_FALSE(out.in_contact);
  // 0.049 N < force_on: still approaching.
  out = m.update(0.7, V2(0.25, 0.0), V2(0.0, 0.049), true);
  EXPECT_EQ(m.state(), ContactState::kApproaching);
  EXPECT_FALSE(out.in_contact);
  // |(0.03, 0.04)| = 0.05 N = force_on: contact (the magnitude counts, not a component).
  out = m.update(0.8, V2(0.21, -0.001), V2(0.03, 0.04), true);
  EXPECT_EQ(m.state(), ContactState::kExploring);
  EXPECT_TRUE(out.in_contact);
  EXPECT_TRUE(out.exploring);
  expectTransition(m, 1, 0.8, ContactState::kApproaching, ContactState::kExploring,
                   "contact detected");
  expectV2(out.n_perp, V2(0.0, 1.0));
  expectV2(out.n_par, V2(-1.0, 0.0));
  expectV2(out.x_d, V2(0.6, -0.005));  // x_t - n_perp delta
  expectV2(m.lastContactPoint(), V2(0.21, 0.0));
  // Between force_off and force_on: stays in contact; below force_off: off.
  out = m.update(0.9, V2(0.3, -0.001), V2(0.0, 0.021), true);
  EXPECT_TRUE(out.in_contact);
  out = m.update(1.0, V2(0.31, -0.001), V2(0.0, 0.0199), true);
  EXPECT_FALSE(out.in_contact);
  EXPECT_EQ(m.state(), ContactState::kExploring);  // the lost-contact timer only started
  // Off again: needs force_on to come back, not force_off.
  out = m.update(1.01, V2(0.31, -0.001), V2(0.0, 0.03), true);
  EXPECT_FALSE(out.in_contact);
  out = m.update(1.02, V2(0.31, -0.001), V2(0.0, 0.05), true);
  EXPECT_TRUE(out.in_contact);
  EXPECT_EQ(m.transitionCount(), 2u);
}

TEST(ContactStateMachine, InvalidOrNonFiniteSensorReadsNoContact) {
  ContactStateMachine m(floorConfig(), floorLine());
  m.start(0.0);
  EXPECT_FALSE(m.update(0.1, V2(0.2, 0.0), V2(0.0, 1.0), false).in_contact);
  EXPECT_FALSE(m.update(0.2, V2(0.2, 0.0), V2(NAN, 1.0), true).in_contact);
  EXPECT_EQ(m.state(), ContactState::kApproaching);
  EXPECT_TRUE(m.update(0.3, V2(0.2, 0.0), V2(0.0, 1.0), true).in_contact);
  // In contact, an invalid sensor switches contact off at once.
  EXPECT_FALSE(m.update(0.4, V2(0.2, 0.0), V2(0.0, 1.0), false).in_contact);
}

TEST(ContactStateMachine, GeometrySourceUsesSignedDistanceHysteresis) {
  ContactConfig c = floorConfig();
  c.source = ContactSource::kGeometry;
  c.distance_on = 0.0;
  c.distance_off = 0.002;
  ContactStateMachine m(c, floorLine());
  m.start(0.0);
  // The sensor is ignored: a large force far from the surface is no contact.
  EXPECT_FALSE(m.update(0.1, V2(0.2, 0.05), V2(0.0, 5.0), true).in_contact);
  EXPECT_FALSE(m.update(0.2, V2(0.2, 0.001), kNoForce, false).in_contact);  // sd 1 mm > on
  EXPECT_TRUE(m.update(0.3, V2(0.2, 0.0), kNoForce, false).in_contact);     // sd 0 <= on
  EXPECT_EQ(m.state(), ContactState::kExploring);
  EXPECT_TRUE(m.update(0.4, V2(0.2, 0.0015), kNoForce, false).in_contact);   // <= off
  EXPECT_TRUE(m.update(0.5, V2(0.2, 0.002), kNoForce, false).in_contact);    // = off
  EXPECT_FALSE(m.update(0.6, V2(0.2, 0.0021), kNoForce, false).in_contact);  // > off
  EXPECT_FALSE(m.update(0.7, V2(0.2, 0.0005), kNoForce, false).in_contact);  // needs <= on
  EXPECT_TRUE(m.update(0.8, V2(0.2, -0.001), kNoForce, false).in_contact);
  EXPECT_FALSE(m.update(0.9, V2(NAN, 0.0), kNoForce, false).in_contact);
}

TEST(ContactStateMachine, LostContactTimerNeedsContinuousAbsence) {
  ContactStateMachine m = exploring(floorConfig(), floorLine(), V2(0.3, -0.001), 1.0);
  m.update(1.1, V2(0.35, -0.001), V2(0.0, 0.1), true);  // last contact point (0.35, 0)
  // Contact absent from t = 1.2; back at 1.35 (0.15 s < 0.2 s): timer restarts.
  for (double t : {1.2, 1.3, 1.34}) {
    m.update(t, V2(0.36, 0.01), kNoForce, true);
    EXPECT_EQ(m.state(), ContactState::kExploring) << t;
  }
  m.update(1.35, V2(0.37, -0.001), V2(0.0, 0.1), true);  // last contact point (0.37, 0)
  // Absent from 1.36: at 1.36 + 0.199 still exploring, at 1.36 + 0.201 lost.
  m.update(1.36, V2(0.38, 0.02), kNoForce, true);
  m.update(1.36 + 0.199, V2(0.39, 0.03), kNoForce, true);
  EXPECT_EQ(m.state(), ContactState::kExploring);
  const auto& out = m.update(1.36 + 0.201, V2(0.40, 0.04), kNoForce, true);
  EXPECT_EQ(m.state(), ContactState::kApproaching);
  expectTransition(m, m.transitionsKept() - 1, 1.36 + 0.201, ContactState::kExploring,
                   ContactState::kApproaching, "contact lost");
  // Toward the last contact point, pushed approach_delta inside; no integral.
  expectV2(m.approachPoint(), V2(0.37, 0.0));
  expectV2(out.x_d, V2(0.37, -0.003));
  expectV2(out.n_par, V2::Zero());
  EXPECT_FALSE(out.exploring);
  // Contact again: exploring toward the same target.
  const auto& again = m.update(1.7, V2(0.37, -0.001), V2(0.0, 0.1), true);
  EXPECT_EQ(m.state(), ContactState::kExploring);
  expectV2(again.x_d, V2(0.6, -0.005));
}

TEST(ContactStateMachine, ArrivesWithinEpsilonInContactAndHoldsReferences) {
  // Circle of radius 1 at the origin: n_perp at angle phi is (cos, sin).
  const Surface disc = Surface::circle(V2(0.0, 0.0), 1.0);
  ContactConfig c;
  c.x0 = V2(0.0, -1.0);
  const double phi_t = -M_PI / 3.0;
  c.x_target = V2(std::cos(phi_t), std::sin(phi_t));
  c.delta = 0.01;
  c.epsilon = 0.005;
  c.settle_time = 0.05;
  ContactStateMachine m = exploring(c, disc, V2(0.0, -1.0), 0.1);
  // Frame at the tip, not at the target: at angle -pi/2 n_perp = (0, -1), n_par = (1, 0),
  // and x_d = x_t - n_perp delta with that normal.
  expectV2(m.output().n_perp, V2(0.0, -1.0));
  expectV2(m.output().n_par, V2(1.0, 0.0));
  expectV2(m.output().x_d, c.x_target + V2(0.0, c.delta));
  // On the unit circle at angle phi, n_par^T (x - x_d) = n_par^T (x - x_t) = sin(phi - phi_t)
  // (delta drops out): 0.006 rad short of the target that is 0.0060 > epsilon.
  const double phi_far = phi_t - 0.0060;
  m.update(0.2, V2(std::cos(phi_far), std::sin(phi_far)), V2(0.0, 0.1), true);
  EXPECT_EQ(m.state(), ContactState::kExploring);
  expectV2(m.output().x_d, c.x_target - c.delta * V2(std::cos(phi_far), std::sin(phi_far)));
  // Within epsilon (4 mm) but out of contact: no arrival.
  const double phi_near = phi_t - 0.0040;
  const V2 x_near(std::cos(phi_near), std::sin(phi_near));
  const V2 tangent_near(-std::sin(phi_near), std::cos(phi_near));
  const V2 x_d = c.x_target - c.delta * x_near;  // Algorithm 1's x_d at x_near
  ASSERT_LE(std::abs(tangent_near.dot(x_near - x_d)), c.epsilon);
  m.update(0.3, x_near, kNoForce, true);
  EXPECT_EQ(m.state(), ContactState::kExploring);
  // In contact within epsilon from 0.4: the dwell (settle_time 0.05 s) must pass.
  m.update(0.4, x_near, V2(0.0, 0.1), true);
  m.update(0.44, x_near, V2(0.0, 0.1), true);
  EXPECT_EQ(m.state(), ContactState::kExploring);
  // Sliding out of the band restarts the dwell.
  m.update(0.445, V2(std::cos(phi_far), std::sin(phi_far)), V2(0.0, 0.1), true);
  m.update(0.45, x_near, V2(0.0, 0.1), true);
  m.update(0.499, x_near, V2(0.0, 0.1), true);
  EXPECT_EQ(m.state(), ContactState::kExploring);
  const auto& out = m.update(0.501, x_near, V2(0.0, 0.1), true);
  EXPECT_EQ(m.state(), ContactState::kArrived);
  expectTransition(m, m.transitionsKept() - 1, 0.501, ContactState::kExploring,
                   ContactState::kArrived, "target reached");
  EXPECT_FALSE(out.exploring);
  EXPECT_TRUE(out.in_contact);
  expectV2(out.x_d, x_d);
  expectV2(out.n_par, tangent_near);
  expectV2(out.n_perp, V2(std::cos(phi_near), std::sin(phi_near)));
  // Held: the tip moving on does not change the references.
  const auto& held = m.update(0.55, V2(std::cos(phi_t + 0.1), std::sin(phi_t + 0.1)),
                              V2(0.0, 0.1), true);
  EXPECT_EQ(m.state(), ContactState::kArrived);
  expectV2(held.n_par, tangent_near);
  expectV2(held.x_d, x_d);
  // Losing contact for longer than contact_lost_time while arrived: approach again.
  m.update(0.6, V2(0.5, -0.5), kNoForce, true);
  m.update(0.81, V2(0.5, -0.5), kNoForce, true);
  EXPECT_EQ(m.state(), ContactState::kApproaching);
  expectV2(m.approachPoint(), V2(std::cos(phi_t + 0.1), std::sin(phi_t + 0.1)));
  // start() from ARRIVED: back to x0.
  m.update(0.9, x_near, V2(0.0, 0.1), true);
  m.update(0.96, x_near, V2(0.0, 0.1), true);
  ASSERT_EQ(m.state(), ContactState::kArrived);
  EXPECT_TRUE(m.start(1.0));
  EXPECT_EQ(m.state(), ContactState::kApproaching);
  expectV2(m.approachPoint(), c.x0);
  expectV2(m.output().x_d, c.x0 + V2(0.0, c.approach_delta));  // n_perp(x0) = (0, -1)
}

TEST(ContactStateMachine, ArrivalNeedsTheTipToHaveSettled) {
  // Floor line: x_d = (0.6, -0.005), n_par = (-1, 0), tangential error 0.6 - x.
  ContactConfig c = floorConfig();
  c.settle_time = 0.125;   // 8 ticks of 1/64 s (exact binary times)
  c.settle_speed = 0.005;  // at most 0.625 mm of change over a window
  ContactStateMachine m(c, floorLine());
  m.start(-1.0);
  const V2 press(0.0, 0.1);
  // Sliding through the whole band at 32 mm/s: never settled.
  for (int k = 0; k <= 16; ++k) {
    m.update(k / 64.0, V2(0.596 + 0.0005 * k, -0.001), press, true);
    ASSERT_EQ(m.state(), ContactState::kExploring) << "tick " << k;
  }
  // Stopped at x = 0.604 (error -4 mm): one full still window later, arrived.
  for (int k = 17; k < 24; ++k) {
    m.update(k / 64.0, V2(0.604, -0.001), press, true);
    ASSERT_EQ(m.state(), ContactState::kExploring) << "tick " << k;
  }
  m.update(24 / 64.0, V2(0.604, -0.001), press, true);
  EXPECT_EQ(m.state(), ContactState::kArrived);
  EXPECT_DOUBLE_EQ(m.transition(m.transitionsKept() - 1).time, 24 / 64.0);
}

TEST(ContactStateMachine, StartWithNewTargets) {
  const Surface disc = Surface::circle(V2(0.35, 0.25), 0.1);
  ContactConfig c;
  c.x0 = V2(0.35, 0.15);
  c.x_target = V2(0.25, 0.25);
  ContactStateMachine m(c, disc);
  const double a0 = -M_PI / 4.0, at = -3.0 * M_PI / 4.0;
  const V2 x0 = V2(0.35, 0.25) + 0.1 * V2(std::cos(a0), std::sin(a0));
  const V2 xt = V2(0.35, 0.25) + 0.1 * V2(std::cos(at), std::sin(at));
  EXPECT_TRUE(m.start(2.0, x0, xt));
  expectV2(m.output().x_d, x0 - c.approach_delta * V2(std::cos(a0), std::sin(a0)));
  EXPECT_THROW(m.start(2.1, V2(NAN, 0.0), xt), softarm::InvalidParameter);
  expectV2(m.config().x0, x0);  // unchanged
  expectV2(m.config().x_target, xt);
  // Contact at x0: exploring toward the new x_t, with the normal at the contact point.
  m.update(2.2, x0, V2(0.0, 0.1), true);
  ASSERT_EQ(m.state(), ContactState::kExploring);
  expectV2(m.output().x_d, xt - c.delta * V2(std::cos(a0), std::sin(a0)));
}

TEST(ContactStateMachine, FaultStopAndRecovery) {
  ContactStateMachine m(floorConfig(), floorLine());
  EXPECT_FALSE(m.stop(0.0));  // already idle: nothing logged
  EXPECT_FALSE(m.clearFault(0.0));
  EXPECT_EQ(m.transitionCount(), 0u);
  m.start(0.1);
  m.update(0.2, V2(0.2, 0.0), V2(0.0, 0.1), true);
  ASSERT_EQ(m.state(), ContactState::kExploring);
  static const char kReason[] = "mocap stale";
  EXPECT_TRUE(m.fault(0.3, kReason));
  EXPECT_EQ(m.state(), ContactState::kFault);
  EXPECT_EQ(m.transition(m.transitionsKept() - 1).reason, kReason);  // the caller's string
  EXPECT_FALSE(m.output().exploring);
  EXPECT_FALSE(m.fault(0.31, "again"));  // no second entry
  EXPECT_FALSE(m.start(0.4));
  EXPECT_FALSE(m.stop(0.4));
  const auto& out = m.update(0.5, V2(0.3, 0.05), V2(0.0, 0.1), true);
  EXPECT_EQ(m.state(), ContactState::kFault);
  expectV2(out.x_d, V2(0.3, 0.05));
  expectV2(out.n_par, V2::Zero());
  EXPECT_TRUE(m.clearFault(0.6));
  EXPECT_EQ(m.state(), ContactState::kIdle);
  EXPECT_TRUE(m.start(0.7));
  EXPECT_TRUE(m.stop(0.8));
  const std::vector<std::tuple<double, ContactState, ContactState, const char*>> expected{
      {0.1, ContactState::kIdle, ContactState::kApproaching, "task started"},
      {0.2, ContactState::kApproaching, ContactState::kExploring, "contact detected"},
      {0.3, ContactState::kExploring, ContactState::kFault, "mocap stale"},
      {0.6, ContactState::kFault, ContactState::kIdle, "fault cleared"},
      {0.7, ContactState::kIdle, ContactState::kApproaching, "task started"},
      {0.8, ContactState::kApproaching, ContactState::kIdle, "stopped"},
  };
  ASSERT_EQ(m.transitionCount(), expected.size());
  ASSERT_EQ(m.transitionsKept(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    expectTransition(m, i, std::get<0>(expected[i]), std::get<1>(expected[i]),
                     std::get<2>(expected[i]), std::get<3>(expected[i]));
  }
}

TEST(ContactStateMachine, TransitionRingBufferKeepsTheNewest) {
  ContactStateMachine m(floorConfig(), floorLine(), 3);
  // 7 transitions: start/stop alternating at t = 0, 1, ..., 6.
  for (int k = 0; k < 7; ++k) {
    if (k % 2 == 0) {
      m.start(k);
    } else {
      m.stop(k);
    }
  }
  EXPECT_EQ(m.transitionCount(), 7u);
  EXPECT_EQ(m.transitionsKept(), 3u);
  expectTransition(m, 0, 4.0, ContactState::kIdle, ContactState::kApproaching, "task started");
  expectTransition(m, 1, 5.0, ContactState::kApproaching, ContactState::kIdle, "stopped");
  expectTransition(m, 2, 6.0, ContactState::kIdle, ContactState::kApproaching, "task started");
  EXPECT_THROW(m.transition(3), std::out_of_range);
}

TEST(ContactStateMachine, UpdateDoesNotAllocate) {
  ContactStateMachine m(floorConfig(), Surface::polyline({V2(0, 0), V2(0.5, 0), V2(1, 0.1)}), 4);
  m.start(0.0);
  softarm::testing::AllocationCounter counter;
  // Many transitions (overflowing the ring buffer) and every state's branch.
  for (int k = 0; k < 2000; ++k) {
    const double t = 0.001 * k;
    const bool touching = (k / 300) % 2 == 0;
    const V2 x(0.2 + 0.0002 * k, touching ? -0.001 : 0.05);
    m.update(t, x, touching ? V2(0.0, 0.1) : kNoForce, true);
    if (k == 1500) m.fault(t, "test fault");
    if (k == 1600) m.clearFault(t);
    if (k == 1700) m.start(t);
  }
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_GT(m.transitionCount(), 4u);
}

TEST(ContactStateMachine, RejectsBadConfigByName) {
  auto rejection = [](const std::function<void(ContactConfig&)>& edit) -> std::string {
    ContactConfig c = floorConfig();
    edit(c);
    try {
      ContactStateMachine m(c, floorLine());
    } catch (const softarm::InvalidParameter& e) {
      return e.parameter();
    }
    return "(accepted)";
  };
  EXPECT_EQ(rejection([](ContactConfig&) {}), "(accepted)");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.x0.x() = NAN; }), "x0");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.x_target.y() = INFINITY; }), "x_target");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.delta = -0.001; }), "delta");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.approach_delta = -0.001; }), "approach_delta");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.epsilon = 0.0; }), "epsilon");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.contact_lost_time = -1.0; }), "contact_lost_time");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.settle_time = NAN; }), "settle_time");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.settle_speed = 0.0; }), "settle_speed");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.force_on = 0.01; }), "force_on");  // < off
  EXPECT_EQ(rejection([](ContactConfig& c) { c.force_off = -0.01; }), "force_off");
  EXPECT_EQ(rejection([](ContactConfig& c) { c.distance_on = 0.003; }), "distance_on");
  EXPECT_THROW(ContactStateMachine(floorConfig(), floorLine(), 0), softarm::InvalidParameter);
}

// ---- Algorithm 1 against an independent evaluation ----
//
// A tip path slides along a line and along a circle; every tick the machine's
// x_d, n_par, n_perp and its arrival decision are compared with Algorithm 1
// (lines 7-9) evaluated here from the closed-form contact frame of each
// primitive at the point closest to x (written from the primitive's definition,
// not through Surface): n_perp the outward unit normal, n_par = n_perp rotated
// by +90 degrees, x_d = x_t - n_perp delta, EXPLORING while the tangential
// error |n_par^T (x - x_d)| of the same tick exceeds epsilon or the tip is out
// of contact, then ARRIVED (settle_time = 0: the notes' first crossing), with
// x_d, n_par, n_perp held from the arrival tick.

V2 rot90(const V2& v) { return V2(-v.y(), v.x()); }

// For ASSERT_TRUE, so a wrong reference stops the run at its first tick.
::testing::AssertionResult nearV2(const char* what, const V2& got, const V2& want) {
  if ((got - want).lpNorm<Eigen::Infinity>() <= 1e-12) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << what << " = (" << got.x() << ", " << got.y()
                                       << "), Algorithm 1 gives (" << want.x() << ", "
                                       << want.y() << ")";
}

struct ClosedForm {
  std::function<V2(const V2&)> normal;  // outward unit normal at the point closest to x
  std::function<V2(double)> point;      // surface point of path parameter s
};

// Line through a and b; outward on the left of a -> b; s = arc length from a.
ClosedForm lineClosedForm(const V2& a, const V2& b) {
  const V2 d = (b - a) / (b - a).norm();
  const V2 n = rot90(d);
  return {[n](const V2&) { return n; }, [a, d](double s) { V2 p = a + s * d; return p; }};
}

// Disc of center c and radius r; s = polar angle.
ClosedForm circleClosedForm(const V2& c, double r) {
  return {[c](const V2& x) { V2 n = (x - c) / (x - c).norm(); return n; },
          [c, r](double s) { V2 p = c + r * V2(std::cos(s), std::sin(s)); return p; }};
}

struct IndependentRun {
  int arrival_tick = -1;     // first tick the machine was expected in ARRIVED
  int target_normal_early = 0;  // in-contact ticks before it on which the
                                // target-normal variant would already arrive
};

// 200 approach ticks toward x0 (out of contact), then a slide from s0 to s_t
// that slows down quadratically (ends at s_t with zero speed after
// slide_ticks), pressed 0.5..1.5 mm into the obstacle, with a 100-tick lift-off
// 2 mm outside (no force, shorter than contact_lost_time) in the middle, then
// 500 ticks at s_t.
// (void, with the result through `run`: gtest's ASSERT_* return from the function.)
void checkAgainstIndependentEvaluation(const Surface& surface, const ClosedForm& cf, double s0,
                                       double s_t, const ContactConfig& base, const char* label,
                                       IndependentRun& run) {
  ContactConfig c = base;
  c.x0 = cf.point(s0);
  c.x_target = cf.point(s_t);
  c.settle_time = 0.0;
  ContactStateMachine m(c, surface);
  const double dt = 1e-3;
  m.start(0.0);
  const V2 press(0.0, 0.1);  // |f| = 0.1 N >= force_on
  const int approach_ticks = 200, slide_ticks = 4000, lift_from = 1500, lift_to = 1600;
  const int total = approach_ticks + slide_ticks + 500;
  const V2 n_x0 = cf.normal(c.x0);
  const V2 target_normal = cf.normal(c.x_target);
  run = IndependentRun{};
  V2 held_xd, held_par, held_perp;
  bool in_contact_seen = false;
  for (int k = 1; k <= total; ++k) {
    const double t = k * dt;
    SCOPED_TRACE(std::string(label) + ", tick " + std::to_string(k));
    if (k <= approach_ticks) {
      // Toward x0 from 3 cm outside, no force: APPROACHING toward x0 pushed in.
      const V2 x = c.x0 + n_x0 * (0.03 * (1.0 - double(k) / approach_ticks) + 0.001);
      const auto& out = m.update(t, x, kNoForce, true);
      ASSERT_EQ(m.state(), ContactState::kApproaching);
      expectV2(out.x_d, c.x0 - n_x0 * c.approach_delta);
      expectV2(out.n_par, V2::Zero());
      expectV2(out.n_perp, V2::Zero());
      continue;
    }
    const int j = k - approach_ticks;  // 1..
    const double u = std::max(0.0, 1.0 - double(j) / slide_ticks);
    const double s = s_t + (s0 - s_t) * u * u;
    const bool lifted = j >= lift_from && j < lift_to;
    const double depth = lifted ? -0.002 : 0.001 + 0.0005 * std::sin(0.013 * j);
    const V2 on_surface = cf.point(s);
    const V2 x = on_surface - depth * cf.normal(on_surface);
    const auto& out = m.update(t, x, lifted ? kNoForce : press, true);
    EXPECT_EQ(out.in_contact, !lifted);
    if (!lifted) in_contact_seen = true;
    if (run.arrival_tick < 0) {
      // Algorithm 1, lines 7-9, at the contact point of this tick.
      const V2 n_perp = cf.normal(x);
      const V2 n_par = rot90(n_perp);
      const V2 x_d = c.x_target - n_perp * c.delta;
      ASSERT_TRUE(nearV2("n_perp", out.n_perp, n_perp));
      ASSERT_TRUE(nearV2("n_par", out.n_par, n_par));
      ASSERT_TRUE(nearV2("x_d", out.x_d, x_d));
      const bool arrive = !lifted && std::abs(n_par.dot(x - x_d)) <= c.epsilon;
      // The variant with the normal at the target, x_d = x_t - n_perp(x_t) delta.
      const V2 x_d_target = c.x_target - target_normal * c.delta;
      if (!arrive && !lifted && std::abs(n_par.dot(x - x_d_target)) <= c.epsilon) {
        ++run.target_normal_early;
      }
      if (arrive) {
        run.arrival_tick = k;
        held_xd = x_d;
        held_par = n_par;
        held_perp = n_perp;
      }
      ASSERT_EQ(m.state(), in_contact_seen ? (arrive ? ContactState::kArrived
                                                     : ContactState::kExploring)
                                           : ContactState::kApproaching);
      EXPECT_EQ(out.exploring, m.state() == ContactState::kExploring);
    } else {
      ASSERT_EQ(m.state(), ContactState::kArrived);
      ASSERT_TRUE(nearV2("held x_d", out.x_d, held_xd));
      ASSERT_TRUE(nearV2("held n_par", out.n_par, held_par));
      ASSERT_TRUE(nearV2("held n_perp", out.n_perp, held_perp));
      EXPECT_FALSE(out.exploring);
    }
  }
  EXPECT_GT(run.arrival_tick, approach_ticks + lift_to) << label;
}

ContactConfig independentConfig() {
  ContactConfig c;
  c.delta = 0.02;  // large, so a normal read at the wrong point shows in x_d
  c.approach_delta = 0.012;
  c.epsilon = 0.005;
  c.contact_lost_time = 0.2;
  return c;
}

TEST(ContactStateMachine, Algorithm1OnALineMatchesAnIndependentEvaluation) {
  // A tilted line (outward: left of a -> b), sliding 10 cm from s = 0.3 to 0.2.
  const V2 a(0.55, 0.05), b(0.25, 0.21);
  IndependentRun run;
  checkAgainstIndependentEvaluation(Surface::line(a, b), lineClosedForm(a, b), 0.3, 0.2,
                                    independentConfig(), "line", run);
  EXPECT_GT(run.arrival_tick, 0);
}

TEST(ContactStateMachine, Algorithm1OnACircleMatchesAnIndependentEvaluation) {
  // The shipped circle, from -45 deg round its underside to -100 deg.
  const V2 center(0.35, 0.25);
  const double r = 0.1;
  IndependentRun run;
  checkAgainstIndependentEvaluation(Surface::circle(center, r), circleClosedForm(center, r),
                                    -M_PI / 4.0, -100.0 * M_PI / 180.0, independentConfig(),
                                    "circle", run);
  EXPECT_GT(run.arrival_tick, 0);
  // The path discriminates: a machine that evaluated the arrival test with the
  // normal at the target (x_d = x_t - n_perp(x_t) delta against n_par at the tip)
  // would have arrived on these earlier in-contact ticks.
  EXPECT_GT(run.target_normal_early, 10);
}

// ---- YAML: surfaces and contact ----

std::string configErrorKey(const std::string& yaml) {
  try {
    softarm::parseImpedanceTask(YAML::Load(yaml), "test.yaml", 5);
  } catch (const softarm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("test.yaml: " + e.key() + ": "), std::string::npos)
        << e.what();
    return e.key();
  }
  return "(accepted)";
}

const char* kImpedanceYaml = R"(
controller:
  impedance:
    stiffness: [10.0, 12.0]
    damping: 1.0
    integral_gain: 20.0
    integral_limit: 0.05
)";

std::string withContact(const std::string& contact, const std::string& surfaces) {
  return std::string(kImpedanceYaml) + "  contact:\n" + contact + "surfaces:\n" + surfaces;
}

const char* kContact =
    "    source: force_sensor\n    x0: [0.4, 0.163]\n    x_target: [0.3, 0.163]\n";
const char* kCircle = "  - {name: disc, type: circle, center: [0.35, 0.25], radius: 0.1}\n";

TEST(ImpedanceTaskYaml, ParsesSurfacesAndContact) {
  const std::string yaml = withContact(
      "    source: geometry\n    x0: [0.4, 0.163]\n    x_target: [0.3, 0.163]\n"
      "    surface: wall\n    delta: 0.004\n    epsilon: 0.003\n    force_on: 0.08\n"
      "    approach_delta: 0.002\n    distance_off: 0.001\n"
      "    settle_time: 0.25\n    settle_speed: 0.01\n",
      std::string(kCircle) + "  - {name: wall, type: line, a: [1.0, 0.15], b: [0.0, 0.15]}\n"
                             "  - name: chain\n    type: polyline\n"
                             "    points: [[0, 0], [1, 0], [1, 1]]\n");
  const softarm::ImpedanceTaskConfig c = softarm::parseImpedanceTask(YAML::Load(yaml), "t", 5);
  EXPECT_EQ(c.surface_name, "wall");
  EXPECT_EQ(c.surface.kind(), Surface::Kind::kLine);
  expectV2(c.surface.closest(V2(0.3, 0.1)).normal, V2(0.0, -1.0));
  EXPECT_EQ(c.contact.source, ContactSource::kGeometry);
  expectV2(c.contact.x0, V2(0.4, 0.163));
  expectV2(c.contact.x_target, V2(0.3, 0.163));
  EXPECT_DOUBLE_EQ(c.contact.delta, 0.004);
  EXPECT_DOUBLE_EQ(c.contact.approach_delta, 0.002);
  EXPECT_DOUBLE_EQ(c.contact.epsilon, 0.003);
  EXPECT_DOUBLE_EQ(c.contact.settle_time, 0.25);
  EXPECT_DOUBLE_EQ(c.contact.settle_speed, 0.01);
  EXPECT_DOUBLE_EQ(c.contact.force_on, 0.08);
  EXPECT_DOUBLE_EQ(c.contact.force_off, ContactConfig().force_off);  // default kept
  EXPECT_DOUBLE_EQ(c.contact.distance_off, 0.001);
  EXPECT_DOUBLE_EQ(c.contact.contact_lost_time, ContactConfig().contact_lost_time);
  expectV2(c.gains.stiffness, V2(10.0, 12.0));
  expectV2(c.gains.damping, V2(1.0, 1.0));

  // One surface: `contact.surface` may be omitted.
  const auto single =
      softarm::parseImpedanceTask(YAML::Load(withContact(kContact, kCircle)), "t", 5);
  EXPECT_EQ(single.surface.kind(), Surface::Kind::kCircle);
  EXPECT_DOUBLE_EQ(single.surface.radius(), 0.1);
  EXPECT_EQ(single.contact.source, ContactSource::kForceSensor);
}

TEST(ImpedanceTaskYaml, ErrorsNameTheirKey) {
  EXPECT_EQ(configErrorKey(withContact(kContact, kCircle)), "(accepted)");
  EXPECT_EQ(configErrorKey(
                withContact(kContact, "  - {type: circle, center: [0, 0], radius: 0}\n")),
            "surfaces[0].radius");
  EXPECT_EQ(configErrorKey(withContact(kContact, "  - {type: square, center: [0, 0]}\n")),
            "surfaces[0].type");
  EXPECT_EQ(configErrorKey(withContact(kContact, "  - {type: line, a: [0, 0], b: [0, 0]}\n")),
            "surfaces[0].b");
  EXPECT_EQ(configErrorKey(withContact(kContact, "  - {type: line, a: [0, 0], c: [0, 0]}\n")),
            "surfaces[0].c");
  EXPECT_EQ(configErrorKey(withContact(
                kContact, std::string(kCircle) + "  - {type: polyline, points: [[0, 0], [1]]}\n")),
            "surfaces[1].points[1]");
  EXPECT_EQ(configErrorKey(withContact(
                kContact, std::string(kCircle) +
                              "  - {type: polyline, points: [[0, 0], [1, 0], [1, 0]]}\n")),
            "surfaces[1].points[2]");
  EXPECT_EQ(configErrorKey(withContact(kContact, std::string(kCircle) + kCircle)),
            "surfaces[1].name");  // duplicate name
  EXPECT_EQ(configErrorKey(withContact(
                kContact, std::string(kCircle) + "  - {type: line, a: [0, 0], b: [1, 0]}\n")),
            "controller.contact.surface");  // two surfaces, none chosen
  EXPECT_EQ(configErrorKey(withContact(std::string(kContact) + "    surface: nope\n", kCircle)),
            "controller.contact.surface");
  EXPECT_EQ(configErrorKey(withContact("    source: sonar\n    x0: [0, 0]\n    x_target: [0, 0]\n",
                                       kCircle)),
            "controller.contact.source");
  EXPECT_EQ(configErrorKey(withContact("    source: geometry\n    x0: [0, 0, 1]\n"
                                       "    x_target: [0, 0]\n",
                                       kCircle)),
            "controller.contact.x0");
  EXPECT_EQ(configErrorKey(withContact("    source: geometry\n    x0: [0, 0]\n", kCircle)),
            "controller.contact.x_target");
  EXPECT_EQ(configErrorKey(withContact(std::string(kContact) + "    force_off: 0.1\n", kCircle)),
            "controller.contact.force_on");  // force_on (default 0.05) < force_off
  EXPECT_EQ(configErrorKey(withContact(std::string(kContact) + "    epsilon: 0\n", kCircle)),
            "controller.contact.epsilon");
  EXPECT_EQ(configErrorKey(withContact(std::string(kContact) + "    delay: 0\n", kCircle)),
            "controller.contact.delay");
  EXPECT_EQ(configErrorKey(std::string(kImpedanceYaml) + "  contact:\n" + kContact), "surfaces");
}

}  // namespace
