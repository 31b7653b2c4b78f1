// A participant for the security tests (docs/design.md, "Security"): an
// intruder, a writer without permission, a sender and a receiver of a
// plaintext marker. One participant per process (runtime::UseSecurity is
// per process).
//
//   security_probe --domain D [--security DIR --identity NAME] MODE
//   MODE:
//     --can-write-twist          create a writer on nrmc/control/twist:
//                                prints "writer: created" (exit 0) or "writer: refused: ..." (exit 3)
//     --flood-twists S           for S s write twists (feedback mode, 0.5 m/s) for frames 0, 1, ...
//                                cycling to 5000, 1 kHz; prints "twists: N written, M readers matched"
//     --send-marker TEXT S       for S s write update requests whose client is TEXT (100 Hz)
//     --receive-marker TEXT S    for S s take update requests; prints "marker: N received"
// Exit 2: bad usage or credentials (the bad file named), 1: a DDS error.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "runtime/participant.h"
#include "runtime/topic_table.h"
#include "runtime/types.h"

namespace {
using namespace nrmc;
using Clock = std::chrono::steady_clock;

int Fail(const Status& s, int code) {
  std::fprintf(stderr, "security_probe: %s\n", s.message().c_str());
  return code;
}

double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> a(argv + 1, argv + argc);
  uint32_t domain = 0;
  std::string dir, identity, mode, text;
  double seconds = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    auto next = [&]() -> std::string { return i + 1 < a.size() ? a[++i] : std::string(); };
    if (a[i] == "--domain") domain = static_cast<uint32_t>(std::atoi(next().c_str()));
    else if (a[i] == "--security") dir = next();
    else if (a[i] == "--identity") identity = next();
    else if (a[i] == "--can-write-twist") mode = a[i];
    else if (a[i] == "--flood-twists") mode = a[i], seconds = std::atof(next().c_str());
    else if (a[i] == "--send-marker" || a[i] == "--receive-marker") {
      mode = a[i];
      text = next();
      seconds = std::atof(next().c_str());
    } else {
      std::fprintf(stderr, "security_probe: unknown argument %s\n", a[i].c_str());
      return 2;
    }
  }
  if (mode.empty()) return Fail(Status::InvalidArgument("no mode"), 2);
  if (!dir.empty())
    if (Status s = runtime::UseSecurity(dir, identity); !s.ok()) return Fail(s, 2);
  // The probe speaks as the component whose topic it writes (writer identity,
  // docs/design.md): what keeps it out is security, not the identity check.
  const char* as = mode == "--flood-twists"   ? "servo-controller"
                   : mode == "--send-marker"  ? "predictor"
                                              : "security-probe";
  auto participant = runtime::Participant::Create(domain, as);
  if (!participant.ok()) return Fail(participant.status(), 1);
  const runtime::RunQos run;

  if (mode == "--can-write-twist") {
    auto w = runtime::MakeWriter<nrmc_control_Twist>(*participant, runtime::topics::kTwist, run);
    if (!w.ok()) {
      std::printf("writer: refused: %s\n", w.status().message().c_str());
      return 3;
    }
    std::printf("writer: created\n");
    return 0;
  }
  if (mode == "--flood-twists") {
    auto w = runtime::MakeWriter<nrmc_control_Twist>(*participant, runtime::topics::kTwist, run);
    if (!w.ok()) return Fail(w.status(), 1);
    long written = 0;
    int matched = 0;
    const auto start = Clock::now();
    for (uint64_t frame = 0; Since(start) < seconds; frame = (frame + 1) % 5000) {
      nrmc_control_Twist t{};
      t.frame = frame;
      t.mode = 2;
      t.phase = nrmc_common_PHASE_CANCELLING;
      t.velocity[0] = 0.5;
      if (w->Write(t).ok()) ++written;
      matched = std::max(matched, w->Matched());
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    std::printf("twists: %ld written, %d readers matched\n", written, matched);
    return 0;
  }
  if (mode == "--send-marker") {
    auto w = runtime::MakeWriter<nrmc_model_UpdateRequest>(*participant, runtime::topics::kUpdateRequest, run);
    if (!w.ok()) return Fail(w.status(), 1);
    long written = 0;
    int matched = 0;
    const auto start = Clock::now();
    while (Since(start) < seconds) {
      nrmc_model_UpdateRequest r{};
      r.client = text.data();
      r.reason = text.data();
      r.seq = static_cast<uint64_t>(++written);
      (void)w->Write(r);
      matched = std::max(matched, w->Matched());
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    std::printf("marker: %ld sent, %d readers matched\n", written, matched);
    return 0;
  }
  auto r = runtime::MakeReader<nrmc_model_UpdateRequest>(*participant, runtime::topics::kUpdateRequest, run);
  if (!r.ok()) return Fail(r.status(), 1);
  long received = 0;
  const auto start = Clock::now();
  while (Since(start) < seconds) {
    auto n = r->Take([&](const nrmc_model_UpdateRequest& m, const dds_sample_info_t&) {
      if (m.client != nullptr && text == m.client) ++received;
    });
    if (!n.ok()) return Fail(n.status(), 1);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::printf("marker: %ld received\n", received);
  return 0;
}
