#include "storage/model_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <Eigen/Dense>

#include "model_store.pb.h"
#include "storage/record_io.h"

namespace nrmc {
namespace {

namespace fs = std::filesystem;

constexpr char kPrefix[] = "model-";
constexpr char kSuffix[] = ".nrmcm";
constexpr char kTempSuffix[] = ".tmp";
constexpr int kVersionDigits = 10;  // uint32 max has 10 digits, so names sort like versions

// Sizes and values are checked by the one model check (core/appearance_model.h,
// CheckModelHeader and ValidateModel), shared with the DDS conversion.

template <typename Repeated>
void CopyTo(const double* data, Eigen::Index n, Repeated* out) {
  out->Reserve(static_cast<int>(n));
  out->Add(data, data + n);
}

// Errors of one file, each "<what>: <field> ...".
class Checker {
 public:
  explicit Checker(const std::string& what) : what_(what) {}
  Status Bad(const std::string& reason) const { return Status::InvalidArgument(what_ + ": " + reason); }

  // Checks a repeated double field's length and finiteness.
  template <typename Repeated>
  Status Values(const Repeated& values, const char* field, int64_t expected, const std::string& expected_text) const {
    if (values.size() != expected)
      return Bad(std::string(field) + " has " + std::to_string(values.size()) + " values, expected " +
                 (expected_text.empty() ? "" : expected_text + " = ") + std::to_string(expected));
    return Finite(values, field);
  }
  template <typename Repeated>
  Status Finite(const Repeated& values, const char* field) const {
    for (int i = 0; i < values.size(); ++i)
      if (!std::isfinite(values.Get(i))) return Bad(std::string(field) + "[" + std::to_string(i) + "] is not finite");
    return Status::Ok();
  }
 private:
  const std::string& what_;
};

template <typename Repeated>
Eigen::Map<const Eigen::MatrixXd> AsMatrix(const Repeated& values, Eigen::Index rows, Eigen::Index cols) {
  return Eigen::Map<const Eigen::MatrixXd>(values.data(), rows, cols);
}

// Lengths and finiteness; whether it is a rotation is the model check's.
Result<Pose> PoseFromProto(const store::Pose& p, const Checker& check) {
  NRMC_RETURN_IF_ERROR(check.Values(p.rotation(), "reference_pose.rotation", 9, ""));
  NRMC_RETURN_IF_ERROR(check.Values(p.translation(), "reference_pose.translation", 3, ""));
  Pose pose = Pose::Identity();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) pose.linear()(i, j) = p.rotation(3 * i + j);
  pose.translation() = Eigen::Vector3d(p.translation(0), p.translation(1), p.translation(2));
  return pose;
}

Status PcaFromProto(const store::IncrementalPcaState& p, int dim, const Checker& check, StoredModel* out) {
  if (!p.has_count()) return check.Bad("pca.count is missing");
  if (!p.has_total_scatter()) return check.Bad("pca.total_scatter is missing");
  const int64_t r = p.sigma_size();
  if (r > dim) return check.Bad("pca.sigma has " + std::to_string(r) + " values, more than dim = " + std::to_string(dim));
  NRMC_RETURN_IF_ERROR(check.Values(p.mean(), "pca.mean", dim, "dim"));
  NRMC_RETURN_IF_ERROR(check.Values(p.basis(), "pca.basis", int64_t{dim} * r, "dim*r (r: sigma values)"));
  NRMC_RETURN_IF_ERROR(check.Finite(p.sigma(), "pca.sigma"));
  IncrementalPcaOptions options;
  options.forgetting = p.forgetting();
  options.max_rank = p.max_rank();
  options.rank_tolerance = p.rank_tolerance();
  IncrementalPcaState state;
  state.count = p.count();
  state.mean = Eigen::Map<const Eigen::VectorXd>(p.mean().data(), dim);
  state.basis = AsMatrix(p.basis(), dim, r);
  state.sigma = Eigen::Map<const Eigen::VectorXd>(p.sigma().data(), r);
  state.total_scatter = p.total_scatter();
  // FromState checks options, orthonormality, descending sigma, count and scatter.
  auto pca = IncrementalPca::FromState(dim, options, std::move(state));
  if (!pca.ok()) return check.Bad("pca: " + pca.status().message());
  out->pca = pca->state();
  out->pca_options = pca->options();
  return Status::Ok();
}

Status Errno(const std::string& path, const std::string& what, int err) {
  return Status::Io(path + ": " + what + ": " + std::strerror(err));
}

// Makes a rename in `dir` durable.
Status SyncDirectory(const std::string& dir) {
  int fd;
  do fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  while (fd < 0 && errno == EINTR);
  if (fd < 0) return Errno(dir, "cannot open directory to fsync it", errno);
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) return Errno(dir, "fsync of the directory", err);
  return Status::Ok();
}

}  // namespace

std::string ModelFileName(uint32_t version) {
  char digits[16];
  std::snprintf(digits, sizeof(digits), "%010u", static_cast<unsigned>(version));
  return std::string(kPrefix) + digits + kSuffix;
}

std::optional<uint32_t> ParseModelFileName(const std::string& name) {
  const size_t prefix = sizeof(kPrefix) - 1, suffix = sizeof(kSuffix) - 1;
  if (name.size() != prefix + kVersionDigits + suffix) return std::nullopt;
  if (name.compare(0, prefix, kPrefix) != 0 || name.compare(prefix + kVersionDigits, suffix, kSuffix) != 0)
    return std::nullopt;
  uint64_t v = 0;
  for (int i = 0; i < kVersionDigits; ++i) {
    const char c = name[prefix + i];
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + static_cast<uint64_t>(c - '0');
  }
  if (v > UINT32_MAX) return std::nullopt;
  return static_cast<uint32_t>(v);
}

store::PersistedModel ToProto(const StoredModel& m) {
  store::PersistedModel p;
  p.set_version(m.version);
  p.set_created_unix_ns(m.created_unix_ns);
  p.set_origin(m.origin);
  p.set_learned_frames(m.learned_frames);
  p.set_dt(m.dt);
  const Subspace& s = m.model.subspace;
  p.set_dim(static_cast<int32_t>(s.mean.size()));
  p.set_k(static_cast<int32_t>(s.basis.cols()));
  p.set_theta(s.theta);
  CopyTo(s.mean.data(), s.mean.size(), p.mutable_mean());
  CopyTo(s.basis.data(), s.basis.size(), p.mutable_basis());
  CopyTo(s.eigenvalues.data(), s.eigenvalues.size(), p.mutable_eigenvalues());
  const Manifold& g = m.model.manifold;
  p.set_knots(g.knots());
  CopyTo(g.control_points().data(), g.control_points().size(), p.mutable_control_points());
  p.set_period_s(g.period());
  p.set_fit_rms(g.fit_rms());
  if (m.model.torus) {
    const TorusManifold& t = *m.model.torus;
    store::Torus* q = p.mutable_torus();
    q->set_knots_fast(t.knots_fast());
    q->set_knots_slow(t.knots_slow());
    CopyTo(t.control_points().data(), t.control_points().size(), q->mutable_control_points());
    q->set_period_fast_s(t.period_fast());
    q->set_period_slow_s(t.period_slow());
    q->set_fit_rms(t.fit_rms());
  }
  store::Pose* pose = p.mutable_reference_pose();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) pose->add_rotation(m.reference_pose.linear()(i, j));
    pose->add_translation(m.reference_pose.translation()(i));
  }
  if (m.pca.mean.size() > 0) {
    store::IncrementalPcaState* q = p.mutable_pca();
    q->set_count(m.pca.count);
    CopyTo(m.pca.mean.data(), m.pca.mean.size(), q->mutable_mean());
    CopyTo(m.pca.basis.data(), m.pca.basis.size(), q->mutable_basis());
    CopyTo(m.pca.sigma.data(), m.pca.sigma.size(), q->mutable_sigma());
    q->set_total_scatter(m.pca.total_scatter);
    q->set_forgetting(m.pca_options.forgetting);
    q->set_max_rank(m.pca_options.max_rank);
    q->set_rank_tolerance(m.pca_options.rank_tolerance);
  }
  return p;
}

Result<StoredModel> FromProto(const store::PersistedModel& p, const std::string& what) {
  const Checker check(what);
  const struct {
    bool present;
    const char* field;
  } required[] = {{p.has_version(), "version"}, {p.has_dt(), "dt"},       {p.has_dim(), "dim"},
                  {p.has_k(), "k"},             {p.has_theta(), "theta"}, {p.has_knots(), "knots"},
                  {p.has_period_s(), "period_s"}, {p.has_reference_pose(), "reference_pose"}};
  for (const auto& r : required)
    if (!r.present) return check.Bad(std::string(r.field) + " is missing");
  const int32_t dim = p.dim(), k = p.k(), knots = p.knots();
  NRMC_ASSIGN_OR_RETURN(Pose pose, PoseFromProto(p.reference_pose(), check));
  const ModelHeader header{p.learned_frames(), p.dt(), pose};
  const store::Torus& tp = p.torus();
  if (p.has_torus())
    for (const auto& [present, field] : {std::pair{tp.has_knots_fast(), "torus.knots_fast"}, std::pair{tp.has_knots_slow(), "torus.knots_slow"},
                                         std::pair{tp.has_period_fast_s(), "torus.period_fast_s"}, std::pair{tp.has_period_slow_s(), "torus.period_slow_s"}})
      if (!present) return check.Bad(std::string(field) + " is missing");
  NRMC_RETURN_IF_ERROR(CheckModelHeader({dim, k, knots, p.eigenvalues_size(), p.theta(), p.period_s(), p.fit_rms(),
                                         tp.knots_fast(), tp.knots_slow(), tp.period_fast_s(), tp.period_slow_s(),
                                         tp.fit_rms()},
                                        header, what));
  NRMC_RETURN_IF_ERROR(check.Values(p.mean(), "mean", dim, "dim"));
  NRMC_RETURN_IF_ERROR(check.Values(p.basis(), "basis", int64_t{dim} * k, "dim*k"));
  NRMC_RETURN_IF_ERROR(check.Finite(p.eigenvalues(), "eigenvalues"));
  NRMC_RETURN_IF_ERROR(check.Values(p.control_points(), "control_points", int64_t{k} * knots, "k*knots"));

  Subspace s;
  s.mean = Eigen::Map<const Eigen::VectorXd>(p.mean().data(), dim);
  s.basis = AsMatrix(p.basis(), dim, k);
  s.eigenvalues = Eigen::Map<const Eigen::VectorXd>(p.eigenvalues().data(), p.eigenvalues_size());
  s.theta = p.theta();
  auto manifold = Manifold::FromControlPoints(AsMatrix(p.control_points(), k, knots), p.period_s(), p.fit_rms());
  if (!manifold.ok()) return check.Bad("control_points: " + manifold.status().message());
  // Aggregate initialisation: a Manifold has no default state.
  StoredModel out{p.version(), p.created_unix_ns(), p.origin(), p.learned_frames(), p.dt(),
                  AppearanceModel{std::move(s), std::move(manifold).value(), std::nullopt}, pose, {}, {}};
  if (p.has_torus()) {
    const int64_t cells = int64_t{tp.knots_fast()} * tp.knots_slow();
    NRMC_RETURN_IF_ERROR(check.Values(tp.control_points(), "torus.control_points", k * cells, "k*knots_fast*knots_slow"));
    auto torus = TorusManifold::FromControlPoints(AsMatrix(tp.control_points(), k, static_cast<int>(cells)),
                                                  tp.knots_fast(), tp.period_fast_s(), tp.period_slow_s(), tp.fit_rms());
    if (!torus.ok()) return check.Bad("torus.control_points: " + torus.status().message());
    out.model.torus.emplace(std::move(torus).value());
  }
  NRMC_RETURN_IF_ERROR(ValidateModel(out.model, header, what));
  if (p.has_pca()) NRMC_RETURN_IF_ERROR(PcaFromProto(p.pca(), dim, check, &out));
  return out;
}

Result<StoredModel> ReadModelFile(const std::string& path, std::optional<uint32_t> expected_version) {
  NRMC_ASSIGN_OR_RETURN(RecordReader reader, RecordReader::Open(path, kModelFileFormat));
  std::string payload, extra;
  NRMC_ASSIGN_OR_RETURN(bool got, reader.Next(&payload));
  if (!got) {
    if (reader.truncated()) return Status::InvalidArgument(reader.warning());
    return Status::InvalidArgument(path + ": truncated: the file holds no record");
  }
  NRMC_ASSIGN_OR_RETURN(bool more, reader.Next(&extra));
  if (more) return Status::InvalidArgument(path + ": more than one record (a model file holds exactly one)");
  if (reader.truncated())
    return Status::InvalidArgument(reader.warning() + " after the model record (a model file holds exactly one)");
  store::PersistedModel proto;
  if (!proto.ParseFromString(payload))
    return Status::InvalidArgument(path + ": the record is not a valid PersistedModel protobuf");
  NRMC_ASSIGN_OR_RETURN(StoredModel model, FromProto(proto, path));
  if (expected_version && model.version != *expected_version)
    return Status::InvalidArgument(path + ": version " + std::to_string(model.version) +
                                   " in the file, " + std::to_string(*expected_version) + " in the name");
  return model;
}

Result<ModelStore> ModelStore::Open(const std::string& dir) {
  if (dir.empty()) return Status::InvalidArgument("model store: empty directory name");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Status::Io(dir + ": cannot create the model store directory: " + ec.message());
  if (!fs::is_directory(dir, ec)) return Status::Io(dir + ": not a directory");
  return ModelStore(dir);
}

std::string ModelStore::PathOf(uint32_t version) const { return (fs::path(dir_) / ModelFileName(version)).string(); }

Status ModelStore::Save(const StoredModel& model) {
  const std::string path = PathOf(model.version);
  const store::PersistedModel proto = ToProto(model);
  // What LoadLatest would reject must not be saved (and then published).
  NRMC_RETURN_IF_ERROR(FromProto(proto, path + ": cannot save an invalid model").status());
  std::string bytes;
  if (!proto.SerializeToString(&bytes)) return Status::Internal(path + ": protobuf serialization failed");

  const std::string temp = path + kTempSuffix;
  const auto discard = [&](Status st) {
    ::unlink(temp.c_str());  // best effort: a stale temporary is ignored by LoadLatest anyway
    return st;
  };
  {
    auto writer = RecordWriter::Create(temp, kModelFileFormat, CreateMode::kTruncate);
    if (!writer.ok()) return discard(writer.status());
    Status st = writer->Append(bytes);
    if (st.ok()) st = writer->Sync();
    if (st.ok()) st = writer->Close();
    if (!st.ok()) return discard(st);
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) return discard(Errno(path, "rename from " + temp, errno));
  return SyncDirectory(dir_);
}

Result<std::vector<uint32_t>> ModelStore::ListVersions() const {
  std::vector<uint32_t> versions;
  std::error_code ec;
  fs::directory_iterator it(dir_, ec);
  if (ec) {
    if (ec == std::errc::no_such_file_or_directory) return versions;
    return Status::Io(dir_ + ": cannot list the model store: " + ec.message());
  }
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (auto v = ParseModelFileName(it->path().filename().string())) versions.push_back(*v);
  }
  if (ec) return Status::Io(dir_ + ": cannot list the model store: " + ec.message());
  std::sort(versions.begin(), versions.end());
  return versions;
}

std::vector<uint32_t> ModelStore::Versions() const {
  auto v = ListVersions();
  return v.ok() ? std::move(v).value() : std::vector<uint32_t>{};
}

Result<ModelStore::Loaded> ModelStore::LoadLatest() const {
  NRMC_ASSIGN_OR_RETURN(std::vector<uint32_t> versions, ListVersions());
  Loaded loaded;
  for (auto it = versions.rbegin(); it != versions.rend(); ++it) {
    auto model = ReadModelFile(PathOf(*it), *it);
    if (model.ok()) {
      loaded.model = std::move(model).value();
      break;
    }
    loaded.rejected.push_back(model.status().message());
  }
  return loaded;
}

}  // namespace nrmc
