// What every node of the graph shares, in one place: the event loop, the
// status reporter, the readiness gate, endpoints from the topic table, the
// resend rule for outputs, and main(). A node derives from Component and
// holds only what is specific to it: its stage (core/stages), the
// conversions IDL <-> stage structs and its handlers (docs/design.md,
// "Stages"). Single-threaded: everything runs on the loop.
#pragma once

#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "config.pb.h"
#include "core/status.h"
#include "runtime/frame_order.h"
#include "runtime/loop.h"
#include "runtime/node_main.h"
#include "runtime/status_reporter.h"
#include "runtime/topic_table.h"
#include "runtime/types.h"

namespace nrmc::runtime {

class Component {
 public:
  virtual ~Component() = default;
  Component(const Component&) = delete;
  Component& operator=(const Component&) = delete;

  // The readiness gate (Ready() polled until it holds, then the status
  // READY with ReadyDetail() and OnReady()), then the loop until the run
  // ends, a signal or an error.
  Status Run();

  // Builds a node: its constructor, the status reporter, then its Init().
  template <typename Node, typename... Args>
  static Result<std::unique_ptr<Node>> Make(Args&&... args) {
    std::unique_ptr<Node> node(new Node(std::forward<Args>(args)...));
    NRMC_RETURN_IF_ERROR(node->Component::Start());  // never a node's own Start()
    return node;
  }

 protected:
  Component(const Participant& participant, std::string name, RunQos run);

  // The node's endpoints and state; the status reporter exists already.
  virtual Status Init() = 0;
  // Whether the node's inputs are matched (checked every 20 ms until true).
  virtual bool Ready() = 0;
  virtual std::string ReadyDetail() const = 0;
  // The progress the READY status carries (-1: none).
  virtual double ReadyProgress() const { return -1; }
  virtual Status OnReady() { return Status::Ok(); }
  // What Run() returns once the loop has ended with `loop_status`.
  virtual Status AfterLoop(Status loop_status) { return loop_status; }

  // A reader of a table topic, watched by the loop (on_data on new samples;
  // none: not watched). It takes only the table writer's samples; the
  // others are counted on the status (runtime/writer_identity.h).
  template <typename T>
  Status In(Reader<T>* reader, const char* topic, Loop::Handler on_data) {
    NRMC_ASSIGN_OR_RETURN(*reader, MakeReader<T>(participant_, topic, run_));
    CountRefusedWriters(*reader, status());
    return on_data ? loop_.Watch(reader->get(), std::move(on_data)) : Status::Ok();
  }
  // A writer of a table topic.
  template <typename T>
  Status Out(Writer<T>* writer, const char* topic) {
    NRMC_ASSIGN_OR_RETURN(*writer, MakeWriter<T>(participant_, topic, run_));
    return Status::Ok();
  }
  // Publishes one output; a fresh one (not a resend of a repeated frame's
  // cached output) counts as a processed frame.
  template <typename T>
  Status Emit(Writer<T>& writer, const T& msg, bool resend) {
    NRMC_RETURN_IF_ERROR(writer.Write(msg));
    return resend ? Status::Ok() : status().CountFrame();
  }
  // A line on stdout, flushed (the launcher shows it as [name] ...).
  void Say(const std::string& line) const;
  // Realtime: at the end of the run, say how many frames of this periodic input
  // never came (`order`'s skipped frames: where a frame was lost on its way).
  void SaySkippedAtEnd(std::string input, const FrameOrder* order) { skip_reports_.emplace_back(std::move(input), order); }

  StatusReporter& status() { return *status_; }
  const std::string& name() const { return name_; }
  const RunQos& run_qos() const { return run_; }

  const Participant& participant_;
  Loop loop_;

 private:
  Status Start();
  std::string name_;
  RunQos run_;
  std::optional<StatusReporter> status_;
  std::vector<std::pair<std::string, const FrameOrder*>> skip_reports_;
  void SaySkipped() const;
};

// The run's QoS choices from a configuration's `run` section.
RunQos RunQosOf(const config::Run& run);

// main() of a node type: flags, configuration (validated), signals,
// participant, Node::Create, Run. Node provides `using Config`, `static
// NodeInfo Info()`, `static Status Validate(const Config&, const std::string&)`
// and `static Result<std::unique_ptr<Node>> Create(const Config&, const Participant&)`.
template <typename Node>
int ComponentMain(int argc, char** argv) {
  using Config = typename Node::Config;
  return NodeMain<Config>(argc, argv, Node::Info(), &Node::Validate,
                          [](const Config& config, const Participant& participant) -> Status {
                            NRMC_ASSIGN_OR_RETURN(std::unique_ptr<Node> node, Node::Create(config, participant));
                            return node->Run();
                          });
}

}  // namespace nrmc::runtime
