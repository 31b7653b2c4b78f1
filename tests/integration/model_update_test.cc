// The manifold update end to end (issue 5): the object's motion changes
// mid-run; with the update on, the predictor's persistent prediction error
// asks the learner's incremental-PCA service for a new model and cancelling
// recovers; with it off, cancelling stays degraded. Lockstep, so every number
// is reproducible (the frames after a request wait for its outcome).
//
// Windows (camera-sim's summary, core RhoWindows): rho_before_change over
// [cancel start + settle, change), rho_late over the last 10 s (the update
// must have happened before it starts).
//
// DDS domains (one per test; every integration test has its own, 100..229):
//   170 ChangeRecoversWithTheUpdate            compose/oscillatory-change.pbtxt
//   171 ChangeStaysDegradedWithoutTheUpdate    compose/oscillatory-change-noupdate.pbtxt
//   172 NewModeRecoversWithTheUpdate           compose/oscillatory-newmode.pbtxt
//   173 NewModeStaysDegradedWithoutTheUpdate   compose/oscillatory-newmode-noupdate.pbtxt
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "config/config.h"
#include "core/closed_loop.h"
#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainChange = 170;
constexpr unsigned kDomainChangeOff = 171;
constexpr unsigned kDomainNewMode = 172;
constexpr unsigned kDomainNewModeOff = 173;

struct Run {
  LaunchResult launch;
  std::string predictor_log, learner_log;  // <out>/<component>.log (the run is --quiet)
  double rho_before = NAN, rho_after = NAN, rho_late = NAN, updates = NAN, model_t = NAN;
};

double Num(const std::string& json, const std::string& key) {
  const std::optional<double> v = JsonNumber(json, key);
  EXPECT_TRUE(v.has_value()) << "no \"" << key << "\" in summary.json:\n" << json;
  return v.value_or(std::nan(""));
}

Run LaunchScenario(const std::string& compose_name, unsigned domain, const TempDir& tmp) {
  Run r;
  const auto start = Clock::now();
  r.launch = Launch(ComposeFile(compose_name), domain, tmp / "out", 240, {"--quiet"});
  r.predictor_log = ReadFile(tmp / "out/predictor.log");
  r.learner_log = ReadFile(tmp / "out/manifold-learner.log");
  std::printf("[integration] %s: nrmc-launch exit %d after %.1f s\n", compose_name.c_str(), r.launch.run.exit_code,
              SecondsSince(start));
  EXPECT_EQ(r.launch.run.exit_code, 0) << Tail(r.launch.lines, 80);
  if (r.launch.summary.empty()) {
    ADD_FAILURE() << "no summary.json";
    return r;
  }
  r.rho_before = Num(r.launch.summary, "rho_before_change");
  r.rho_after = Num(r.launch.summary, "rho_after_change");
  r.rho_late = Num(r.launch.summary, "rho_late");
  r.updates = Num(r.launch.summary, "model_updates");
  r.model_t = Num(r.launch.summary, "model_received_t_s");
  std::printf("[integration] %s: rho before the change %.5f, after %.5f, late %.5f (%.2fx); %g model updates, "
              "last model at t = %.2f s\n",
              compose_name.c_str(), r.rho_before, r.rho_after, r.rho_late, r.rho_late / r.rho_before, r.updates,
              r.model_t);
  return r;
}

// With the update: at least one new model, received before the late window
// (t = 36 s), and the late rho within 1.5x of the pre-change rho.
void ExpectRecovered(const Run& r, const TempDir& tmp) {
  EXPECT_LT(r.rho_before, 0.03);
  EXPECT_GE(r.updates, 1);
  EXPECT_LT(r.model_t, 36.0);
  EXPECT_LE(r.rho_late, 1.5 * r.rho_before) << "rho_late " << r.rho_late << " vs before " << r.rho_before;
  EXPECT_NE(r.predictor_log.find("update trigger: requesting an update"), std::string::npos) << r.predictor_log;
  EXPECT_NE(r.learner_log.find("model v2 published (update 1 from predictor-"), std::string::npos) << r.learner_log;
  // The model store holds every published version.
  for (int v = 1; v <= 1 + static_cast<int>(r.updates); ++v) {
    char name[64];
    std::snprintf(name, sizeof(name), "out/models/model-%010d.nrmcm", v);
    EXPECT_TRUE(fs::exists(tmp / name)) << name;
  }
}

// Without: no update, and the late rho well above 1.5x the pre-change one;
// the graph equals the in-process driver (which has no update) on every window.
void ExpectDegraded(const Run& r, const std::string& compose_name) {
  EXPECT_LT(r.rho_before, 0.03);
  EXPECT_EQ(r.updates, 0);
  EXPECT_EQ(r.predictor_log.find("update trigger"), std::string::npos) << "the trigger is off";
  EXPECT_GT(r.rho_late, 1.5 * r.rho_before) << "rho_late " << r.rho_late << " vs before " << r.rho_before;
  auto compose = config::LoadCompose(ComposeFile(compose_name));
  ASSERT_TRUE(compose.ok()) << compose.status().ToString();
  auto sim = config::ToSimulationConfig(*compose);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  auto ref = RunSimulation(*sim);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  std::printf("[integration] in-process %s: rho before %.5f, after %.5f, late %.5f\n", compose_name.c_str(),
              ref->rho_before_change, ref->rho_after_change, ref->rho_late);
  EXPECT_NEAR(r.rho_before, ref->rho_before_change, 0.1 * ref->rho_before_change);
  EXPECT_NEAR(r.rho_late, ref->rho_late, 0.1 * ref->rho_late);
}

TEST(ModelUpdateTest, ChangeRecoversWithTheUpdate) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  ExpectRecovered(LaunchScenario("oscillatory-change.pbtxt", kDomainChange, tmp), tmp);
}

TEST(ModelUpdateTest, ChangeStaysDegradedWithoutTheUpdate) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  ExpectDegraded(LaunchScenario("oscillatory-change-noupdate.pbtxt", kDomainChangeOff, tmp),
                 "oscillatory-change-noupdate.pbtxt");
}

TEST(ModelUpdateTest, NewModeRecoversWithTheUpdate) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  ExpectRecovered(LaunchScenario("oscillatory-newmode.pbtxt", kDomainNewMode, tmp), tmp);
}

TEST(ModelUpdateTest, NewModeStaysDegradedWithoutTheUpdate) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  ExpectDegraded(LaunchScenario("oscillatory-newmode-noupdate.pbtxt", kDomainNewModeOff, tmp),
                 "oscillatory-newmode-noupdate.pbtxt");
}

}  // namespace
}  // namespace nrmc::itest
