#include "recorder/sample_json.h"

#include <cmath>
#include <cstdio>

#include "runtime/raw_topic.h"
#include "runtime/topic_table.h"
#include "runtime/types.h"

namespace nrmc::recorder {
namespace {

// Builds one JSON object: Field(name) then a value; nesting by Open/Close.
class Json {
 public:
  Json& Key(const char* name) {
    Sep();
    out_ += '"';
    out_ += name;
    out_ += "\":";
    fresh_ = true;
    return *this;
  }
  Json& Open(char c = '{') {
    Sep();
    out_ += c;
    fresh_ = true;
    return *this;
  }
  Json& Close(char c = '}') {
    out_ += c;
    fresh_ = false;
    return *this;
  }
  Json& Num(double v) {
    Sep();
    if (std::isnan(v)) {
      out_ += "\"NaN\"";
    } else if (std::isinf(v)) {
      out_ += v > 0 ? "\"Infinity\"" : "\"-Infinity\"";
    } else {
      char b[32];
      std::snprintf(b, sizeof(b), "%.17g", v);
      out_ += b;
    }
    return *this;
  }
  Json& Int(int64_t v) {  // fits a double exactly (32-bit values)
    Sep();
    out_ += std::to_string(v);
    return *this;
  }
  Json& I64(int64_t v) {
    Sep();
    out_ += '"' + std::to_string(v) + '"';
    return *this;
  }
  Json& U64(uint64_t v) {
    Sep();
    out_ += '"' + std::to_string(v) + '"';
    return *this;
  }
  Json& Bool(bool v) {
    Sep();
    out_ += v ? "true" : "false";
    return *this;
  }
  Json& Str(const char* s) {
    Sep();
    out_ += '"';
    for (const char* p = s == nullptr ? "" : s; *p != '\0'; ++p) {
      const unsigned char c = static_cast<unsigned char>(*p);
      if (c == '"' || c == '\\') {
        out_ += '\\';
        out_ += static_cast<char>(c);
      } else if (c < 0x20) {
        char b[8];
        std::snprintf(b, sizeof(b), "\\u%04x", c);
        out_ += b;
      } else {
        out_ += static_cast<char>(c);
      }
    }
    out_ += '"';
    return *this;
  }
  Json& Doubles(const double* v, size_t n) {
    Open('[');
    for (size_t i = 0; i < n; ++i) Num(v[i]);
    return Close(']');
  }
  template <typename Seq>
  Json& DoubleSeq(const Seq& s) {
    return Doubles(s._buffer, s._length);
  }
  Json& Octets(const uint8_t* v, size_t n) {
    uint32_t h = 2166136261u;
    for (size_t i = 0; i < n; ++i) h = (h ^ v[i]) * 16777619u;
    Open().Key("fnv1a32").Int(h).Key("length").Int(static_cast<int64_t>(n));
    return Close();
  }
  std::string Take() { return std::move(out_); }

 private:
  void Sep() {
    if (!fresh_ && !out_.empty()) out_ += ',';
    fresh_ = false;
  }
  std::string out_;
  bool fresh_ = true;
};

void StampsOut(Json& j, const nrmc_common_Stamps& s) {
  j.Open()
      .Key("capture_ns").I64(s.capture_ns)
      .Key("tracker_in_ns").I64(s.tracker_in_ns)
      .Key("tracker_out_ns").I64(s.tracker_out_ns)
      .Key("predictor_in_ns").I64(s.predictor_in_ns)
      .Key("predictor_out_ns").I64(s.predictor_out_ns)
      .Key("servo_in_ns").I64(s.servo_in_ns)
      .Key("servo_out_ns").I64(s.servo_out_ns)
      .Close();
}
void PoseOut(Json& j, const nrmc_common_Pose& p) {
  j.Open().Key("rotation").Doubles(p.rotation, 9).Key("translation").Doubles(p.translation, 3).Close();
}
void IntrinsicsOut(Json& j, const nrmc_common_Intrinsics& k) {
  j.Open().Key("fx").Num(k.fx).Key("fy").Num(k.fy).Key("cx").Num(k.cx).Key("cy").Num(k.cy);
  j.Key("width").Int(k.width).Key("height").Int(k.height).Close();
}
template <typename State>
void StateHead(Json& j, const State& s) {
  j.Key("frame").U64(s.frame).Key("t").Num(s.t).Key("phase").Int(s.phase).Key("pose_jump").Bool(s.pose_jump);
  j.Key("cancel_start").I64(s.cancel_start).Key("pose");
  PoseOut(j, s.pose);
  j.Key("intrinsics");
  IntrinsicsOut(j, s.intrinsics);
}
void CameraStateOut(Json& j, const nrmc_common_CameraState& s) {
  j.Open();
  StateHead(j, s);
  j.Key("depth").DoubleSeq(s.depth).Close();
}

std::string ToJson(const nrmc_camera_Image& m) {
  Json j;
  j.Open().Key("camera_id").Int(m.camera_id).Key("stamps");
  StampsOut(j, m.stamps);
  j.Key("state").Open();
  StateHead(j, m.state);
  j.Key("depth_count").Int(m.state.depth_count).Key("depth").Doubles(m.state.depth, nrmc_camera_IMAGE_MAX_POINTS).Close();
  j.Key("width").Int(m.width).Key("height").Int(m.height).Key("pixels").Octets(m.pixels, nrmc_camera_IMAGE_MAX_PIXELS);
  return j.Close().Take();
}
std::string ToJson(const nrmc_common_CameraState& m) {
  Json j;
  CameraStateOut(j, m);
  return j.Take();
}
std::string ToJson(const nrmc_camera_GroundTruth& m) {
  Json j;
  j.Open().Key("camera_id").Int(m.camera_id).Key("frame").U64(m.frame).Key("t").Num(m.t).Key("phase").Int(m.phase);
  j.Key("residual_px").Num(m.residual_px).Key("passive_px").Num(m.passive_px);
  j.Key("reference_px").DoubleSeq(m.reference_px).Key("oracle_feedforward").DoubleSeq(m.oracle_feedforward);
  j.Key("oracle_lead").DoubleSeq(m.oracle_lead);
  return j.Close().Take();
}
std::string ToJson(const nrmc_camera_ObjectModel& m) {
  Json j;
  j.Open().Key("camera_id").Int(m.camera_id).Key("points_w").DoubleSeq(m.points_w);
  return j.Close().Take();
}
std::string ToJson(const nrmc_vision_Features& m) {
  Json j;
  j.Open().Key("camera_id").Int(m.camera_id).Key("stamps");
  StampsOut(j, m.stamps);
  j.Key("state");
  CameraStateOut(j, m.state);
  j.Key("points").Open('[');
  for (uint32_t i = 0; i < m.points._length; ++i) {
    const nrmc_vision_Feature& f = m.points._buffer[i];
    j.Open().Key("id").Int(f.id).Key("u").Num(f.u).Key("v").Num(f.v).Key("measured").Bool(f.measured);
    j.Key("valid").Bool(f.valid).Close();
  }
  j.Close(']');
  return j.Close().Take();
}
std::string ToJson(const nrmc_model_AppearanceModel& m) {
  Json j;
  j.Open().Key("model_id").Int(m.model_id).Key("version").Int(m.version).Key("created_ns").I64(m.created_ns);
  j.Key("learned_frames").U64(m.learned_frames).Key("dt").Num(m.dt).Key("dim").Int(m.dim).Key("k").Int(m.k);
  j.Key("theta").Num(m.theta).Key("mean").DoubleSeq(m.mean).Key("basis").DoubleSeq(m.basis);
  j.Key("eigenvalues").DoubleSeq(m.eigenvalues).Key("knots").Int(m.knots);
  j.Key("control_points").DoubleSeq(m.control_points).Key("period_s").Num(m.period_s).Key("fit_rms").Num(m.fit_rms);
  j.Key("reference_pose");
  PoseOut(j, m.reference_pose);
  j.Key("torus_knots_fast").Int(m.torus_knots_fast).Key("torus_knots_slow").Int(m.torus_knots_slow);
  j.Key("torus_control_points").DoubleSeq(m.torus_control_points);
  j.Key("torus_period_fast_s").Num(m.torus_period_fast_s).Key("torus_period_slow_s").Num(m.torus_period_slow_s);
  j.Key("torus_fit_rms").Num(m.torus_fit_rms);
  return j.Close().Take();
}
std::string ToJson(const nrmc_model_UpdateRequest& m) {
  Json j;
  j.Open().Key("client").Str(m.client).Key("seq").U64(m.seq).Key("base_version").Int(m.base_version);
  j.Key("dim").Int(m.dim).Key("appearances").DoubleSeq(m.appearances).Key("times").DoubleSeq(m.times);
  j.Key("error_px").Num(m.error_px).Key("reason").Str(m.reason);
  return j.Close().Take();
}
std::string ToJson(const nrmc_model_UpdateReply& m) {
  Json j;
  j.Open().Key("client").Str(m.client).Key("seq").U64(m.seq).Key("ok").Bool(m.ok).Key("error").Str(m.error);
  j.Key("version").Int(m.version).Key("k").Int(m.k).Key("period_s").Num(m.period_s).Key("elapsed_ms").Num(m.elapsed_ms);
  return j.Close().Take();
}
std::string ToJson(const nrmc_control_Prediction& m) {
  Json j;
  j.Open().Key("camera_id").Int(m.camera_id).Key("stamps");
  StampsOut(j, m.stamps);
  j.Key("frame").U64(m.frame).Key("t").Num(m.t).Key("model_version").Int(m.model_version);
  j.Key("observed").Bool(m.observed).Key("usable").Bool(m.usable).Key("phase").Num(m.phase).Key("rate_hz").Num(m.rate_hz);
  j.Key("feedforward").DoubleSeq(m.feedforward).Key("object_lead").DoubleSeq(m.object_lead);
  j.Key("predicted_reference").DoubleSeq(m.predicted_reference);
  j.Key("rejected_observations").Int(m.rejected_observations).Key("reacquisitions").Int(m.reacquisitions);
  j.Key("predicted_ahead").DoubleSeq(m.predicted_ahead);
  return j.Close().Take();
}
std::string ToJson(const nrmc_control_Twist& m) {
  Json j;
  j.Open().Key("camera_id").Int(m.camera_id).Key("stamps");
  StampsOut(j, m.stamps);
  j.Key("frame").U64(m.frame).Key("t").Num(m.t).Key("phase").Int(m.phase).Key("mode").Int(m.mode);
  j.Key("velocity").Doubles(m.velocity, 6).Key("limited").Bool(m.limited).Key("feedforward_used").Bool(m.feedforward_used);
  j.Key("error_norm").Num(m.error_norm).Key("feedforward_skipped").Int(m.feedforward_skipped);
  j.Key("limited_frames").Int(m.limited_frames).Key("lost_feature_frames").Int(m.lost_feature_frames);
  return j.Close().Take();
}
std::string ToJson(const nrmc_system_ComponentStatus& m) {
  Json j;
  j.Open().Key("component").Str(m.component).Key("pid").Int(m.pid).Key("host").Str(m.host).Key("state").Int(m.state);
  j.Key("detail").Str(m.detail).Key("progress").Num(m.progress).Key("frames").U64(m.frames);
  j.Key("dropped").U64(m.dropped).Key("last_warning").Str(m.last_warning).Key("stamp_ns").I64(m.stamp_ns);
  j.Key("refused").Open('[');
  for (uint32_t i = 0; i < m.refused._length; ++i) {
    const nrmc_system_RefusalCount& r = m.refused._buffer[i];
    j.Open().Key("reason").Str(r.reason).Key("topic").Str(r.topic).Key("count").U64(r.count).Close();
  }
  j.Close(']');
  return j.Close().Take();
}

template <typename T>
bool Is(const runtime::TopicInfo& t) {
  return t.descriptor == runtime::TypeSupport<T>::descriptor();
}

}  // namespace

Result<std::string> SampleJson(std::string_view topic, std::string_view cdr) {
  const runtime::TopicInfo* t = runtime::FindTopic(topic);
  if (t == nullptr) return Status::InvalidArgument("not a topic of the graph: " + std::string(topic));
  NRMC_ASSIGN_OR_RETURN(runtime::DecodedSample d, runtime::DecodeCdr(t->descriptor, cdr));
  if (Is<nrmc_camera_Image>(*t)) return ToJson(*d.as<nrmc_camera_Image>());
  if (Is<nrmc_common_CameraState>(*t)) return ToJson(*d.as<nrmc_common_CameraState>());
  if (Is<nrmc_camera_GroundTruth>(*t)) return ToJson(*d.as<nrmc_camera_GroundTruth>());
  if (Is<nrmc_camera_ObjectModel>(*t)) return ToJson(*d.as<nrmc_camera_ObjectModel>());
  if (Is<nrmc_vision_Features>(*t)) return ToJson(*d.as<nrmc_vision_Features>());
  if (Is<nrmc_model_AppearanceModel>(*t)) return ToJson(*d.as<nrmc_model_AppearanceModel>());
  if (Is<nrmc_model_UpdateRequest>(*t)) return ToJson(*d.as<nrmc_model_UpdateRequest>());
  if (Is<nrmc_model_UpdateReply>(*t)) return ToJson(*d.as<nrmc_model_UpdateReply>());
  if (Is<nrmc_control_Prediction>(*t)) return ToJson(*d.as<nrmc_control_Prediction>());
  if (Is<nrmc_control_Twist>(*t)) return ToJson(*d.as<nrmc_control_Twist>());
  if (Is<nrmc_system_ComponentStatus>(*t)) return ToJson(*d.as<nrmc_system_ComponentStatus>());
  return Status::Internal(std::string("no JSON form for type ") + t->type_name());
}

}  // namespace nrmc::recorder
