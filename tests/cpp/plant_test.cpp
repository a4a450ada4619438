// The Plant: exact sample and publish times, zero-order-held commands at their
// times, seeds (noise streams independent of the dynamics), contact events,
// and no heap allocation in the steady state.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "softarm/kinematics.hpp"
#include "softarm/plant/offline_run.hpp"
#include "softarm/plant/plant.hpp"

namespace {

using softarm::plant::Plant;
using softarm::plant::PlantConfig;

std::string config(const std::string& extra = "") {
  return "robot: {segments: 2, lengths: 0.1, masses: 0.05, stiffness: 0.4, damping: 0.03, "
         "actuator_gain: 0.004}\n"
         "surfaces: [{type: line, a: [1.0, 0.06], b: [-1.0, 0.06]}]\n"
         "plant:\n  period: 0.001\n  seed: 11\n"
         "  mocap: {rate: 300.0, latency: 0.0025, dropout: 0.2, occlusion: 0.1, "
         "body_ids: [7, 8, 9]}\n"
         "  contact_sensor: {rate: 700.0, latency: 0.001}\n" +
         extra;
}

PlantConfig parse(const std::string& text) { return softarm::plant::parsePlantConfigText(text, "t"); }

Eigen::VectorXd bend(double dp) {  // both segments bend toward the wall
  return (Eigen::VectorXd(4) << 50 + dp, 50 - dp, 50 + dp, 50 - dp).finished();
}

TEST(Plant, SampleAndPublishTimesAreExact) {
  Plant plant(parse(config()));
  softarm::plant::MocapSample m;
  plant.prepare(m);
  softarm::plant::ContactSample s;
  const int64_t mocap_period = 3333333, sensor_period = 1428571;  // rounded to whole ns
  std::vector<int64_t> captures, samples;
  int64_t t = 0;
  const int64_t chunks[] = {1, 999999, 4000000, 1234567, 10000000, 7, 2765426};
  for (int rep = 0; rep < 20; ++rep) {
    for (int64_t c : chunks) {
      t += c;
      plant.advanceTo(t);
      while (plant.popMocap(t, m)) {
        EXPECT_EQ(m.publish_ns, m.capture_ns + 2500000);
        EXPECT_LE(m.publish_ns, t);
        EXPECT_EQ(m.bodies.size(), 3u);
        EXPECT_EQ(m.bodies[0].id, 7);
        captures.push_back(m.capture_ns);
      }
      EXPECT_GT(plant.nextMocapPublishNs(), t);
      while (plant.popContact(t, s)) {
        EXPECT_EQ(s.publish_ns, s.sample_ns + 1000000);
        samples.push_back(s.sample_ns);
      }
      EXPECT_GT(plant.nextContactPublishNs(), t);
    }
  }
  ASSERT_GT(captures.size(), 60u);
  for (int64_t c : captures) EXPECT_EQ(c % mocap_period, 0) << c;
  for (size_t i = 1; i < captures.size(); ++i) EXPECT_GT(captures[i], captures[i - 1]);
  // Every sensor sample, none skipped.
  ASSERT_EQ(samples.size(), static_cast<size_t>((t - 1000000) / sensor_period + 1));
  for (size_t i = 0; i < samples.size(); ++i) EXPECT_EQ(samples[i], static_cast<int64_t>(i) * sensor_period);
  const auto stats = plant.stats();
  EXPECT_EQ(stats.mocap_captured, static_cast<uint64_t>(t / mocap_period + 1));
  EXPECT_EQ(stats.mocap_captured - stats.mocap_dropped,
            captures.size() + (plant.nextMocapPublishNs() == INT64_MAX ? 0u : 1u));
}

TEST(Plant, CommandsAreHeldFromTheirRowTime) {
  const PlantConfig c = parse(config());
  Plant plant(c);
  Eigen::MatrixXd table(3, 5);
  table << 0.0, 50, 50, 50, 50,       //
      0.0123456, 80, 20, 60, 40,      // between two periods
      0.030, 10, 90, 50, 50;
  const auto schedule = softarm::plant::pressureScheduleFromTable(table, 2, "t");
  struct Sink : softarm::plant::OfflineSink {
    void command(int64_t t, int64_t row, const Eigen::VectorXd&) override {
      times.push_back(t);
      rows.push_back(row);
    }
    void mocap(const softarm::plant::MocapSample&) override {}
    void contact(const softarm::plant::ContactSample&) override {}
    void event(const softarm::plant::ContactEvent&) override {}
    void state(int64_t k, const softarm::plant::PlantTruth& t) override {
      EXPECT_EQ(t.t_ns, k * 1000000);
      commands.push_back(t.commands);
      pressures.push_back(t.pressures);
    }
    std::vector<int64_t> times, rows;
    std::vector<Eigen::VectorXd> commands, pressures;
  } sink;
  ASSERT_TRUE(softarm::plant::runOffline(plant, schedule, 50000000, sink));
  EXPECT_EQ(sink.times, (std::vector<int64_t>{0, 12345600, 30000000}));
  EXPECT_EQ(sink.rows, (std::vector<int64_t>{0, 1, 2}));
  ASSERT_EQ(sink.commands.size(), 51u);
  EXPECT_EQ(sink.commands[12], Eigen::VectorXd(table.row(0).tail(4).transpose()));
  EXPECT_EQ(sink.commands[13], Eigen::VectorXd(table.row(1).tail(4).transpose()));
  EXPECT_EQ(sink.commands[30], Eigen::VectorXd(table.row(2).tail(4).transpose()));
  // The valve lag from the row time (T = 0.02 s default): at t = 20 ms.
  const double expected = 80.0 + (50.0 - 80.0) * std::exp(-(0.020 - 0.0123456) / 0.02);
  EXPECT_NEAR(sink.pressures[20][0], expected, 1e-12);
}

TEST(Plant, SeedsChangeTheNoiseNotTheDynamics) {
  const PlantConfig c = parse(config());
  Plant a(c, 5), b(c, 5), other(c, 6);
  softarm::plant::MocapSample ma, mb, mo;
  a.prepare(ma);
  b.prepare(mb);
  other.prepare(mo);
  for (Plant* p : {&a, &b, &other}) p->setCommand(bend(15.0));
  int frames = 0, differing = 0;
  for (int64_t t = 1000000; t <= 300000000; t += 1000000) {
    for (Plant* p : {&a, &b, &other}) p->advanceTo(t);
    EXPECT_EQ(a.truth().q, b.truth().q);
    EXPECT_EQ(a.truth().q, other.truth().q);  // noise never feeds back into the arm
    while (a.popMocap(t, ma)) {
      ASSERT_TRUE(b.popMocap(t, mb));
      ++frames;
      for (size_t k = 0; k < ma.bodies.size(); ++k) {
        EXPECT_EQ(ma.bodies[k].position, mb.bodies[k].position);
        EXPECT_EQ(ma.bodies[k].tracked, mb.bodies[k].tracked);
      }
    }
    while (other.popMocap(t, mo)) differing += mo.bodies[1].position != ma.bodies[1].position;
  }
  EXPECT_GT(frames, 50);
  EXPECT_GT(differing, 0);
}

TEST(Plant, ContactOnsetIsBetweenTheSamplesAround) {
  Plant plant(parse(config()));
  plant.setCommand(bend(40.0));
  double last_penetration = 0.0;
  int64_t last_t = 0;
  softarm::plant::ContactEvent e;
  int onsets = 0;
  for (int64_t t = 1000000; t <= 400000000; t += 1000000) {
    plant.advanceTo(t);
    const double pen = plant.truth().penetration;
    while (plant.popEvent(e)) {
      if (e.kind != softarm::plant::ContactEvent::Kind::kOnset) continue;
      ++onsets;
      EXPECT_EQ(e.frame, 2);
      EXPECT_GT(e.time, last_t * 1e-9);
      EXPECT_LE(e.time, t * 1e-9);
      EXPECT_EQ(last_penetration, 0.0);
      EXPECT_GT(pen, 0.0);
    }
    last_penetration = pen;
    last_t = t;
  }
  EXPECT_GE(onsets, 1);
  EXPECT_GE(plant.stats().restarts, 1);
}

// The Schur-complement Newton solver against SUNDIALS' dense LU on the same
// run (tight tolerances, contact made and broken, commands every 1 ms): the
// same trajectory and events, and no more Newton work. Newton forgives small
// errors in its linear solve, so this end-to-end check is coarse; the solve
// itself is checked against the dense LU in second_order_solver_test.cpp.
TEST(Plant, LinearSolversAgree) {
  PlantConfig schur = parse(config("  integrator: {rtol: 1.0e-9, atol: 1.0e-10}\n"));
  PlantConfig dense = parse(config("  integrator: {rtol: 1.0e-9, atol: 1.0e-10, linear_solver: dense}\n"));
  ASSERT_EQ(schur.integrator.linear_solver, softarm::plant::LinearSolverKind::kSchur);
  ASSERT_EQ(dense.integrator.linear_solver, softarm::plant::LinearSolverKind::kDense);
  Plant a(schur), b(dense);
  double worst = 0.0;
  std::vector<double> onsets_a, onsets_b;
  softarm::plant::ContactEvent e;
  for (int k = 1; k <= 600; ++k) {
    const Eigen::VectorXd command = bend(40.0 * std::sin(2.0 * M_PI * 2.5 * k * 1e-3));
    a.setCommand(command);
    b.setCommand(command);
    a.advanceTo(k * 1000000);
    b.advanceTo(k * 1000000);
    worst = std::max(worst, (a.truth().q - b.truth().q).cwiseAbs().maxCoeff());
    while (a.popEvent(e)) onsets_a.push_back(e.time);
    while (b.popEvent(e)) onsets_b.push_back(e.time);
  }
  EXPECT_LT(worst, 1e-7);
  ASSERT_GE(onsets_a.size(), 2u);  // contact made and broken
  ASSERT_EQ(onsets_a.size(), onsets_b.size());
  for (size_t i = 0; i < onsets_a.size(); ++i) EXPECT_NEAR(onsets_a[i], onsets_b[i], 1e-8);
  const auto sa = a.stats(), sb = b.stats();
  EXPECT_NEAR(static_cast<double>(sa.steps), static_cast<double>(sb.steps), 0.03 * sb.steps);
  EXPECT_NEAR(static_cast<double>(sa.newton_iterations), static_cast<double>(sb.newton_iterations),
              0.03 * sb.newton_iterations);
}

// The tightest tolerances the config accepts: pressure steps on a five-segment
// arm at rest (each a kink in p(t) that the method's history carries, and
// which at atol <= 1e-11 used to end in CV_ERR_FAILURE at h = 1e-9), then the
// tip pressed into a wall and released. The run completes, and its trajectory
// agrees with the same run at rtol = 1e-10, atol = 1e-11 to what those allow;
// the events agree to the root finder's precision. (Independent references at
// these tolerances: tests/python/test_plant_integration.py.)
std::string fiveSegments(const std::string& tolerances) {
  return "robot: {segments: 5, lengths: 0.1, masses: 0.05, stiffness: 0.4, damping: 0.03, "
         "actuator_gain: 0.004}\n"
         "surfaces: [{type: line, a: [1.0, 0.1], b: [0.0, 0.1]}]\n"
         "plant:\n  period: 0.001\n  integrator: " + tolerances + "\n";
}

TEST(Plant, TightestTolerancesThroughPressureStepsAndContact) {
  Plant tight(parse(fiveSegments("{rtol: 1.0e-12, atol: 1.0e-12}")));
  Plant reference(parse(fiveSegments("{rtol: 1.0e-10, atol: 1.0e-11}")));
  // From rest: a step of every segment at 0.1 s, of the first alone the other
  // way at 0.5 s, a large one of every segment at 1 s that presses the tip into
  // the wall, then 50 ms steps until 1.5 s.
  auto command = [](int k) {
    Eigen::VectorXd p = Eigen::VectorXd::Constant(10, 50.0);
    auto set = [&p](int i, double dp) {
      p[2 * i] = 50.0 + 0.5 * dp;
      p[2 * i + 1] = 50.0 - 0.5 * dp;
    };
    for (int i = 0; i < 5; ++i) {
      if (k >= 1000) set(i, 60.0 - 10.0 * ((k - 1000) / 50 % 3));
      else if (k >= 500) set(i, i == 0 ? -40.0 : 0.0);
      else if (k >= 100) set(i, 40.0);
    }
    return p;
  };
  double worst_q = 0.0, moved = 0.0;
  std::vector<double> events_tight, events_reference;
  softarm::plant::ContactEvent e;
  for (int k = 0; k < 1500; ++k) {
    const Eigen::VectorXd p = command(k);
    tight.setCommand(p);
    reference.setCommand(p);
    ASSERT_NO_THROW(tight.advanceTo((k + 1) * 1000000)) << "at t = " << (k + 1) << " ms";
    reference.advanceTo((k + 1) * 1000000);
    worst_q = std::max(worst_q, (tight.truth().q - reference.truth().q).cwiseAbs().maxCoeff());
    moved = std::max(moved, tight.truth().q.cwiseAbs().maxCoeff());
    while (tight.popEvent(e)) events_tight.push_back(e.time);
    while (reference.popEvent(e)) events_reference.push_back(e.time);
  }
  EXPECT_GT(moved, 0.3);  // not a trivial run
  EXPECT_LT(worst_q, 1e-8);
  ASSERT_GE(events_tight.size(), 2u);  // contact made and broken
  ASSERT_EQ(events_tight.size(), events_reference.size());
  for (size_t i = 0; i < events_tight.size(); ++i) EXPECT_NEAR(events_tight[i], events_reference[i], 1e-9);
  std::printf("tight run: %ld steps, %ld restarts (%ld after command changes)\n",
              tight.stats().steps, tight.stats().restarts, tight.stats().command_restarts);
}

TEST(Plant, SteadyStateDoesNotAllocate) {
  Plant plant(parse(config()));
  softarm::plant::MocapSample m;
  plant.prepare(m);
  softarm::plant::ContactSample s;
  softarm::plant::ContactEvent e;
  Eigen::VectorXd command = bend(0.0);
  auto tick = [&](int64_t t, double dp) {
    command << 50 + dp, 50 - dp, 50 + dp, 50 - dp;
    plant.setCommand(command);
    plant.advanceTo(t);
    while (plant.popMocap(t, m)) {
    }
    while (plant.popContact(t, s)) {
    }
    while (plant.popEvent(e)) {
    }
    return plant.truth().q[0];
  };
  int64_t t = 0;
  for (int k = 0; k < 50; ++k) tick(t += 1000000, 10.0 * std::sin(0.01 * k));
  softarm::testing::AllocationCounter counter;
  double sum = 0.0;
  for (int k = 0; k < 200; ++k) sum += tick(t += 1000000, 10.0 * std::sin(0.01 * k));
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
