// The model store: bit-exact round trips, the newest valid version wins,
// truncated / corrupted / inconsistent newer files are rejected by name (and
// left alone) in favour of the previous version, temporaries are ignored, a
// missing directory is no model, and a saver SIGKILLed at random moments
// never leaves a final file that does not load.
#include "storage/model_store.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/QR>
#include <gtest/gtest.h>

#include "core/random.h"
#include "model_store.pb.h"
#include "storage/record_io.h"
#include "temp_dir.h"

namespace nrmc {
namespace {

namespace fs = std::filesystem;

class ModelStoreTest : public ScratchDirTest {
 protected:
  ModelStoreTest() : ScratchDirTest("model_store") {}
};

Eigen::MatrixXd Gaussian(Eigen::Index rows, Eigen::Index cols, uint64_t seed) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = GaussianAt(seed, static_cast<uint64_t>(i));
  return m;
}

Eigen::MatrixXd Orthonormal(Eigen::Index rows, Eigen::Index cols, uint64_t seed) {
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(Gaussian(rows, cols, seed));
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(rows, cols);
  FixBasisSigns(&q);
  return q;
}

// A valid model of dimension d with k components, `knots` control points and
// an incremental PCA state of rank r (r = 0: no PCA state stored).
StoredModel MakeModel(uint32_t version, int d, int k, int knots, int r, uint64_t seed) {
  Subspace s;
  s.mean = Gaussian(d, 1, seed);
  s.basis = Orthonormal(d, k, seed + 1);
  s.eigenvalues.resize(std::min(d, k + 3));
  for (Eigen::Index i = 0; i < s.eigenvalues.size(); ++i) s.eigenvalues(i) = 10.0 / (1.0 + i) + 1e-3 * seed;
  s.theta = 0.99;
  auto manifold = Manifold::FromControlPoints(Gaussian(k, knots, seed + 2), 1.7 + 0.01 * seed, 0.0123);
  EXPECT_TRUE(manifold.ok());
  StoredModel m{version, 1718000000123456789 + static_cast<int64_t>(seed), "learned from 1000 frames", 1000, 0.01,
                AppearanceModel{std::move(s), std::move(manifold).value(), std::nullopt},
                MakePose(Eigen::Vector3d(0.1, -0.2, 0.3), Eigen::Vector3d(0.5, 1e-17, -2.0)), {}, {}};
  if (r > 0) {
    m.pca.count = 123.5;
    m.pca.mean = Gaussian(d, 1, seed + 3);
    m.pca.basis = Orthonormal(d, r, seed + 4);
    m.pca.sigma.resize(r);
    for (int i = 0; i < r; ++i) m.pca.sigma(i) = 50.0 / (1.0 + i);
    m.pca.total_scatter = m.pca.sigma.squaredNorm() * 1.25;
    m.pca_options.forgetting = 0.95;
    m.pca_options.max_rank = r + 2;
    m.pca_options.rank_tolerance = 1e-10;
  }
  return m;
}

template <typename Derived>
bool BitEqual(const Eigen::DenseBase<Derived>& a, const Eigen::DenseBase<Derived>& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  if (a.size() == 0) return true;  // memcmp of null pointers is undefined even for 0 bytes
  const typename Derived::PlainObject pa = a.derived(), pb = b.derived();
  return std::memcmp(pa.data(), pb.data(), sizeof(double) * static_cast<size_t>(pa.size())) == 0;
}

bool BitEqual(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

void ExpectSameModel(const StoredModel& a, const StoredModel& b) {
  EXPECT_EQ(a.version, b.version);
  EXPECT_EQ(a.created_unix_ns, b.created_unix_ns);
  EXPECT_EQ(a.origin, b.origin);
  EXPECT_EQ(a.learned_frames, b.learned_frames);
  EXPECT_TRUE(BitEqual(a.dt, b.dt));
  const Subspace &sa = a.model.subspace, &sb = b.model.subspace;
  EXPECT_TRUE(BitEqual(sa.mean, sb.mean));
  EXPECT_TRUE(BitEqual(sa.basis, sb.basis));
  EXPECT_TRUE(BitEqual(sa.eigenvalues, sb.eigenvalues));
  EXPECT_TRUE(BitEqual(sa.theta, sb.theta));
  EXPECT_TRUE(BitEqual(a.model.manifold.control_points(), b.model.manifold.control_points()));
  EXPECT_TRUE(BitEqual(a.model.manifold.period(), b.model.manifold.period()));
  EXPECT_TRUE(BitEqual(a.model.manifold.fit_rms(), b.model.manifold.fit_rms()));
  EXPECT_TRUE(BitEqual(a.reference_pose.linear(), b.reference_pose.linear()));
  EXPECT_TRUE(BitEqual(a.reference_pose.translation(), b.reference_pose.translation()));
  EXPECT_TRUE(BitEqual(a.pca.count, b.pca.count));
  EXPECT_TRUE(BitEqual(a.pca.mean, b.pca.mean));
  EXPECT_TRUE(BitEqual(a.pca.basis, b.pca.basis));
  EXPECT_TRUE(BitEqual(a.pca.sigma, b.pca.sigma));
  EXPECT_TRUE(BitEqual(a.pca.total_scatter, b.pca.total_scatter));
  EXPECT_TRUE(BitEqual(a.pca_options.forgetting, b.pca_options.forgetting));
  EXPECT_EQ(a.pca_options.max_rank, b.pca_options.max_rank);
  EXPECT_TRUE(BitEqual(a.pca_options.rank_tolerance, b.pca_options.rank_tolerance));
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Writes a model file by hand: the given records in a record file of `format`.
void WriteRecords(const std::string& path, const std::vector<std::string>& records,
                  const char* format = kModelFileFormat) {
  auto w = RecordWriter::Create(path, format);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  for (const auto& r : records) ASSERT_TRUE(w->Append(r).ok());
  ASSERT_TRUE(w->Close().ok());
}

bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

TEST_F(ModelStoreTest, RoundTripIsBitExact) {
  auto store = ModelStore::Open(dir_ + "/a/b/models");
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  EXPECT_EQ(store->dir(), dir_ + "/a/b/models");
  for (uint32_t version : {1u, 2u}) {
    const int r = version == 1 ? 0 : 5;  // without and with an incremental PCA state
    const StoredModel saved = MakeModel(version, 16, 4, 8, r, 11);
    ASSERT_TRUE(store->Save(saved).ok());
    EXPECT_TRUE(fs::exists(store->dir() + "/" + ModelFileName(version)));
    auto loaded = store->LoadLatest();
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    EXPECT_TRUE(loaded->rejected.empty());
    ASSERT_TRUE(loaded->model.has_value());
    ExpectSameModel(*loaded->model, saved);
    auto direct = ReadModelFile(store->PathOf(version), version);
    ASSERT_TRUE(direct.ok()) << direct.status().ToString();
    ExpectSameModel(*direct, saved);
  }
  EXPECT_EQ(store->Versions(), (std::vector<uint32_t>{1, 2}));
  EXPECT_EQ(ModelFileName(3), "model-0000000003.nrmcm");
  EXPECT_EQ(ModelFileName(4294967295u), "model-4294967295.nrmcm");
  EXPECT_EQ(ParseModelFileName("model-4294967295.nrmcm"), 4294967295u);
  EXPECT_EQ(ParseModelFileName("model-4294967296.nrmcm"), std::nullopt);
  EXPECT_EQ(ParseModelFileName("model-0000000003.nrmcm.tmp"), std::nullopt);
  EXPECT_EQ(ParseModelFileName("model-000000003.nrmcm"), std::nullopt);
  EXPECT_EQ(ParseModelFileName("model-00000000x3.nrmcm"), std::nullopt);
}

// A two-rhythm model (docs/design.md, "Two rhythms") keeps its torus bit for
// bit; a torus whose control points do not fill K_1 x K_2 is refused by name.
TEST_F(ModelStoreTest, TwoRhythmModelRoundTripsItsTorus) {
  auto store = ModelStore::Open(dir_ + "/torus");
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  StoredModel saved = MakeModel(1, 16, 4, 8, 0, 21);
  auto torus = TorusManifold::FromControlPoints(Gaussian(4, 20 * 8, 23), 20, 0.81, 4.05, 0.0042);
  ASSERT_TRUE(torus.ok()) << torus.status().ToString();
  saved.model.torus.emplace(*torus);
  ASSERT_TRUE(store->Save(saved).ok());
  auto loaded = ReadModelFile(store->PathOf(1), 1u);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ExpectSameModel(*loaded, saved);
  ASSERT_TRUE(loaded->model.torus.has_value());
  EXPECT_TRUE(BitEqual(loaded->model.torus->control_points(), saved.model.torus->control_points()));
  EXPECT_EQ(loaded->model.torus->knots_fast(), 20);
  EXPECT_EQ(loaded->model.torus->knots_slow(), 8);
  EXPECT_TRUE(BitEqual(loaded->model.torus->period_fast(), 0.81));
  EXPECT_TRUE(BitEqual(loaded->model.torus->period_slow(), 4.05));
  EXPECT_TRUE(BitEqual(loaded->model.torus->fit_rms(), 0.0042));
  // 20 x 8 knots need 320 learned frames: a model of 300 frames is refused naming them.
  saved.learned_frames = 300;
  saved.version = 2;
  EXPECT_FALSE(store->Save(saved).ok());
}

TEST_F(ModelStoreTest, LoadLatestPicksTheHighestVersion) {
  auto store = ModelStore::Open(dir_);
  ASSERT_TRUE(store.ok());
  for (uint32_t v : {3u, 1u, 12u, 5u}) ASSERT_TRUE(store->Save(MakeModel(v, 8, 2, 6, 3, v)).ok());
  EXPECT_EQ(store->Versions(), (std::vector<uint32_t>{1, 3, 5, 12}));
  auto loaded = store->LoadLatest();
  ASSERT_TRUE(loaded.ok());
  ASSERT_TRUE(loaded->model.has_value());
  EXPECT_EQ(loaded->model->version, 12u);
  ExpectSameModel(*loaded->model, MakeModel(12, 8, 2, 6, 3, 12));
  EXPECT_TRUE(loaded->rejected.empty());
  // Saving a version again replaces it.
  StoredModel again = MakeModel(12, 8, 2, 6, 3, 99);
  ASSERT_TRUE(store->Save(again).ok());
  loaded = store->LoadLatest();
  ASSERT_TRUE(loaded.ok() && loaded->model.has_value());
  ExpectSameModel(*loaded->model, again);
}

TEST_F(ModelStoreTest, TruncatedNewestFileIsRejectedAndThePreviousLoaded) {
  auto store = ModelStore::Open(dir_);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->Save(MakeModel(1, 16, 4, 8, 5, 1)).ok());
  ASSERT_TRUE(store->Save(MakeModel(2, 16, 4, 8, 5, 2)).ok());
  const std::string newest = store->PathOf(2);
  const std::string bytes = ReadBytes(newest);
  const size_t header = 8 + 4 + std::strlen(kModelFileFormat) + 8;
  for (size_t cut : {size_t{0}, size_t{5}, header - 1, header, header + 3, header + 8, header + 9, bytes.size() / 2,
                     bytes.size() - 1}) {
    WriteBytes(newest, bytes.substr(0, cut));
    auto loaded = store->LoadLatest();
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    ASSERT_TRUE(loaded->model.has_value()) << cut;
    EXPECT_EQ(loaded->model->version, 1u);
    ASSERT_EQ(loaded->rejected.size(), 1u) << cut;
    EXPECT_TRUE(Contains(loaded->rejected[0], newest + ": ")) << loaded->rejected[0];
    EXPECT_TRUE(Contains(loaded->rejected[0], "truncated")) << cut << ": " << loaded->rejected[0];
    EXPECT_EQ(ReadBytes(newest), bytes.substr(0, cut)) << "a rejected file must be left untouched";
  }
  // The whole-record cut reads "truncated record at offset N (M bytes of K)".
  WriteBytes(newest, bytes.substr(0, bytes.size() - 1));
  auto loaded = store->LoadLatest();
  ASSERT_TRUE(loaded.ok());
  EXPECT_TRUE(Contains(loaded->rejected[0], "truncated record at offset " + std::to_string(header) + " (" +
                                                std::to_string(bytes.size() - 1 - header) + " bytes of " +
                                                std::to_string(bytes.size() - header) + ")"))
      << loaded->rejected[0];
}

TEST_F(ModelStoreTest, CorruptedByteIsRejected) {
  auto store = ModelStore::Open(dir_);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->Save(MakeModel(1, 16, 4, 8, 5, 1)).ok());
  ASSERT_TRUE(store->Save(MakeModel(2, 16, 4, 8, 5, 2)).ok());
  const std::string newest = store->PathOf(2);
  const std::string bytes = ReadBytes(newest);
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 40; ++trial) {
    std::string damaged = bytes;
    const size_t at = trial == 0 ? bytes.size() / 2 : rng() % bytes.size();
    damaged[at] = static_cast<char>(damaged[at] ^ (1 << (rng() % 8)));
    WriteBytes(newest, damaged);
    auto loaded = store->LoadLatest();
    ASSERT_TRUE(loaded.ok());
    ASSERT_TRUE(loaded->model.has_value());
    EXPECT_EQ(loaded->model->version, 1u) << "byte " << at;
    ASSERT_EQ(loaded->rejected.size(), 1u) << "byte " << at;
    EXPECT_TRUE(Contains(loaded->rejected[0], newest + ": ")) << loaded->rejected[0];
    if (trial == 0) {
      EXPECT_TRUE(Contains(loaded->rejected[0], "CRC mismatch")) << loaded->rejected[0];
    }
  }
}

struct Mutation {
  const char* name;
  std::function<void(store::PersistedModel*)> apply;
  const char* expected;  // substring of the rejection, after "<path>: "
};

TEST_F(ModelStoreTest, InconsistentProtobufIsRejectedNamingTheField) {
  auto store = ModelStore::Open(dir_);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->Save(MakeModel(1, 8, 2, 6, 3, 1)).ok());
  const store::PersistedModel good = ToProto(MakeModel(2, 8, 2, 6, 3, 2));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Mutation> mutations = {
      {"short basis", [](auto* p) { p->mutable_basis()->Truncate(12); }, "basis has 12 values, expected dim*k = 16"},
      {"long mean", [](auto* p) { p->add_mean(1); }, "mean has 9 values, expected dim = 8"},
      {"NaN mean", [&](auto* p) { p->set_mean(3, nan); }, "mean[3] is not finite"},
      {"inf basis", [](auto* p) { p->set_basis(5, INFINITY); }, "basis[5] is not finite"},
      {"non-orthonormal basis", [](auto* p) { p->set_basis(0, p->basis(0) * 1.001); }, "basis is not orthonormal"},
      {"version mismatch", [](auto* p) { p->set_version(9); }, "version 9 in the file, 2 in the name"},
      {"missing version", [](auto* p) { p->clear_version(); }, "version is missing"},
      {"missing dim", [](auto* p) { p->clear_dim(); }, "dim is missing"},
      {"odd dim", [](auto* p) { p->set_dim(7); }, "dim 7 is not an even number"},
      {"k > dim", [](auto* p) { p->set_k(9); }, "k 9 is not in [1, dim = 8]"},
      {"k = 0", [](auto* p) { p->set_k(0); }, "k 0 is not in"},
      {"hostile sizes", [](auto* p) { p->set_dim(65536); p->set_k(65536); p->clear_basis(); }, "dim 65536 x k 65536 x knots 6 is too large"},
      {"knots < 4", [](auto* p) { p->set_knots(3); }, "knots 3 is not in [4,"},
      {"knots for the frames", [](auto* p) { p->set_learned_frames(11); },
       "knots 6 needs learned_frames >= 2 x knots (2 frames per knot), got 11"},
      {"period past the frames", [](auto* p) { p->set_period_s(10.01); }, "period_s = 10.01 is not in [2 dt"},
      {"two points", [](auto* p) { p->set_dim(4); }, "dim 4 is not an even number in [6,"},
      {"few eigenvalues", [](auto* p) { p->mutable_eigenvalues()->Truncate(1); }, "eigenvalues has 1 values"},
      {"eigenvalues ascending", [](auto* p) { p->set_eigenvalues(2, p->eigenvalues(1) * 2); },
       "eigenvalues are not descending at index 2"},
      {"negative eigenvalue", [](auto* p) { p->set_eigenvalues(4, -1e-9); }, "eigenvalues[4] = -1e-09 is negative"},
      {"NaN eigenvalue", [&](auto* p) { p->set_eigenvalues(0, nan); }, "eigenvalues[0] is not finite"},
      {"control points", [](auto* p) { p->mutable_control_points()->RemoveLast(); },
       "control_points has 11 values, expected k*knots = 12"},
      {"NaN control point", [&](auto* p) { p->set_control_points(7, nan); }, "control_points[7] is not finite"},
      {"period 0", [](auto* p) { p->set_period_s(0); }, "period_s = 0 is not finite and > 0"},
      {"NaN dt", [&](auto* p) { p->set_dt(nan); }, "dt = nan is not finite and > 0"},
      {"theta > 1", [](auto* p) { p->set_theta(1.5); }, "theta = 1.5 is not in (0, 1]"},
      {"negative fit_rms", [](auto* p) { p->set_fit_rms(-1); }, "fit_rms = -1 is not finite and >= 0"},
      {"scaled rotation", [](auto* p) { p->mutable_reference_pose()->set_rotation(0, 1.1); },
       "reference_pose.rotation is not a rotation matrix"},
      {"reflection", [](auto* p) {
         auto* r = p->mutable_reference_pose()->mutable_rotation();
         for (int j = 0; j < 3; ++j) r->Set(j, -r->Get(j));
       },
       "reference_pose.rotation is not a rotation matrix"},
      {"short translation", [](auto* p) { p->mutable_reference_pose()->mutable_translation()->RemoveLast(); },
       "reference_pose.translation has 2 values, expected 3"},
      {"missing pose", [](auto* p) { p->clear_reference_pose(); }, "reference_pose is missing"},
      {"pca mean", [](auto* p) { p->mutable_pca()->add_mean(0); }, "pca.mean has 9 values, expected dim = 8"},
      {"pca basis size", [](auto* p) { p->mutable_pca()->add_sigma(0.1); },
       "pca.basis has 24 values, expected dim*r (r: sigma values) = 32"},
      {"pca basis", [](auto* p) { p->mutable_pca()->set_basis(0, 2); }, "pca: incremental PCA state: basis is not orthonormal"},
      {"pca sigma", [](auto* p) { p->mutable_pca()->set_sigma(2, 1e6); }, "pca: incremental PCA state: sigma is not descending"},
      {"pca NaN sigma", [&](auto* p) { p->mutable_pca()->set_sigma(1, nan); }, "pca.sigma[1] is not finite"},
      {"pca forgetting", [](auto* p) { p->mutable_pca()->set_forgetting(0); }, "pca: incremental PCA: forgetting"},
      {"pca count", [](auto* p) { p->mutable_pca()->set_count(-1); }, "pca: incremental PCA state: count"},
      {"pca missing count", [](auto* p) { p->mutable_pca()->clear_count(); }, "pca.count is missing"},
  };
  const std::string newest = store->PathOf(2);
  for (const Mutation& m : mutations) {
    store::PersistedModel p = good;
    m.apply(&p);
    WriteRecords(newest, {p.SerializeAsString()});
    const std::string bytes = ReadBytes(newest);
    auto loaded = store->LoadLatest();
    ASSERT_TRUE(loaded.ok()) << m.name;
    ASSERT_TRUE(loaded->model.has_value()) << m.name;
    EXPECT_EQ(loaded->model->version, 1u) << m.name;
    ASSERT_EQ(loaded->rejected.size(), 1u) << m.name;
    EXPECT_TRUE(Contains(loaded->rejected[0], newest + ": " + m.expected))
        << m.name << ": " << loaded->rejected[0];
    EXPECT_EQ(ReadBytes(newest), bytes) << m.name;
  }
  // Framing that is fine for record files but not for a model file.
  const std::string good_bytes = good.SerializeAsString();
  const struct {
    const char* name;
    std::vector<std::string> records;
    const char* format;
    const char* expected;
  } framings[] = {
      {"no record", {}, kModelFileFormat, "truncated: the file holds no record"},
      {"two records", {good_bytes, good_bytes}, kModelFileFormat, "more than one record"},
      {"not a protobuf", {"\xff\xff\xff\xff garbage"}, kModelFileFormat, "the record is not a valid PersistedModel protobuf"},
      {"other format", {good_bytes}, "nrmc.recording", "format \"nrmc.recording\", expected \"nrmc.model\""},
  };
  for (const auto& f : framings) {
    WriteRecords(newest, f.records, f.format);
    auto loaded = store->LoadLatest();
    ASSERT_TRUE(loaded.ok() && loaded->model.has_value()) << f.name;
    EXPECT_EQ(loaded->model->version, 1u) << f.name;
    ASSERT_EQ(loaded->rejected.size(), 1u) << f.name;
    EXPECT_TRUE(Contains(loaded->rejected[0], newest + ": " + f.expected)) << f.name << ": " << loaded->rejected[0];
  }
  // Every newer bad file is listed, newest first.
  WriteRecords(store->PathOf(3), {"junk"});
  auto loaded = store->LoadLatest();
  ASSERT_TRUE(loaded.ok() && loaded->model.has_value());
  EXPECT_EQ(loaded->model->version, 1u);
  ASSERT_EQ(loaded->rejected.size(), 2u);
  EXPECT_TRUE(Contains(loaded->rejected[0], store->PathOf(3)));
  EXPECT_TRUE(Contains(loaded->rejected[1], store->PathOf(2)));
}

TEST_F(ModelStoreTest, SaveRefusesAModelThatCouldNotBeLoaded) {
  auto store = ModelStore::Open(dir_);
  ASSERT_TRUE(store.ok());
  StoredModel bad = MakeModel(4, 8, 2, 6, 3, 1);
  bad.model.subspace.mean(2) = std::numeric_limits<double>::quiet_NaN();
  Status st = store->Save(bad);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st.message(), store->PathOf(4))) << st.message();
  EXPECT_TRUE(Contains(st.message(), "mean[2] is not finite")) << st.message();
  StoredModel no_dt = MakeModel(4, 8, 2, 6, 3, 1);
  no_dt.dt = 0;
  EXPECT_FALSE(store->Save(no_dt).ok());
  EXPECT_TRUE(fs::is_empty(dir_)) << "a refused model leaves nothing behind";
}

TEST_F(ModelStoreTest, SaveIoErrorNamesThePathAndLeavesNoTemporary) {
  auto store = ModelStore::Open(dir_);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->Save(MakeModel(1, 8, 2, 6, 3, 1)).ok());
  // A directory in the way of the final name: the rename fails.
  fs::create_directories(fs::path(store->PathOf(2)) / "occupied");
  Status st = store->Save(MakeModel(2, 8, 2, 6, 3, 2));
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Code::kIo);
  EXPECT_TRUE(Contains(st.message(), store->PathOf(2))) << st.message();
  EXPECT_FALSE(fs::exists(store->PathOf(2) + ".tmp"));
  auto loaded = store->LoadLatest();
  ASSERT_TRUE(loaded.ok() && loaded->model.has_value());
  EXPECT_EQ(loaded->model->version, 1u);
  EXPECT_EQ(loaded->rejected.size(), 1u);  // the directory named like a model file
}

TEST_F(ModelStoreTest, LeftoverTemporaryFilesAndOtherNamesAreIgnored) {
  auto store = ModelStore::Open(dir_);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->Save(MakeModel(1, 8, 2, 6, 3, 1)).ok());
  const std::string full = ReadBytes(store->PathOf(1));
  WriteBytes(store->PathOf(2) + ".tmp", full.substr(0, full.size() / 2));  // a save killed half-way
  WriteBytes(store->PathOf(3) + ".tmp", "");
  WriteBytes(dir_ + "/model-12.nrmcm", "junk");
  WriteBytes(dir_ + "/notes.txt", "junk");
  EXPECT_EQ(store->Versions(), (std::vector<uint32_t>{1}));
  auto loaded = store->LoadLatest();
  ASSERT_TRUE(loaded.ok() && loaded->model.has_value());
  EXPECT_EQ(loaded->model->version, 1u);
  EXPECT_TRUE(loaded->rejected.empty());
  // A later save of that version simply replaces the stale temporary.
  ASSERT_TRUE(store->Save(MakeModel(2, 8, 2, 6, 3, 2)).ok());
  EXPECT_FALSE(fs::exists(store->PathOf(2) + ".tmp"));
  loaded = store->LoadLatest();
  ASSERT_TRUE(loaded.ok() && loaded->model.has_value());
  EXPECT_EQ(loaded->model->version, 2u);
}

TEST_F(ModelStoreTest, EmptyOrMissingDirectoryHasNoModel) {
  const std::string dir = dir_ + "/fresh/models";
  auto store = ModelStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  EXPECT_TRUE(fs::is_directory(dir));
  auto loaded = store->LoadLatest();
  ASSERT_TRUE(loaded.ok());
  EXPECT_FALSE(loaded->model.has_value());
  EXPECT_TRUE(loaded->rejected.empty());
  EXPECT_TRUE(store->Versions().empty());

  fs::remove_all(dir);  // gone after Open: still no model, not an error
  loaded = store->LoadLatest();
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_FALSE(loaded->model.has_value());
  EXPECT_TRUE(store->Versions().empty());

  WriteBytes(dir_ + "/plain-file", "x");
  auto not_dir = ModelStore::Open(dir_ + "/plain-file");
  ASSERT_FALSE(not_dir.ok());
  EXPECT_TRUE(Contains(not_dir.status().message(), dir_ + "/plain-file")) << not_dir.status().message();
  auto under_file = ModelStore::Open(dir_ + "/plain-file/models");
  ASSERT_FALSE(under_file.ok());
  EXPECT_TRUE(Contains(under_file.status().message(), dir_ + "/plain-file/models"));
  EXPECT_FALSE(ModelStore::Open("").ok());
}

// A child saves versions 1, 2, 3, ... of a D = 2000 model and acknowledges
// each through a pipe once Save returned Ok; the parent SIGKILLs it at a
// random moment spread over a few save durations. The newest file must always
// load (rename is atomic: no half-written final file) and be at least the last
// acknowledged version.
TEST_F(ModelStoreTest, SaverKilledAtRandomMomentsLeavesALoadableLatestVersion) {
  constexpr int kDim = 2000, kK = 8, kKnots = 40, kRank = 60;
  StoredModel base = MakeModel(0, kDim, kK, kKnots, kRank, 42);
  auto with_version = [&](uint32_t v) {
    StoredModel m = base;
    m.version = v;
    m.origin = "update " + std::to_string(v) + " from predictor-1234#" + std::to_string(v);
    m.learned_frames = 1000 + v;
    return m;
  };
  // How long a save takes here, to spread the kills over it.
  double save_s = 0;
  {
    auto scratch = ModelStore::Open(dir_ + "/scratch");
    ASSERT_TRUE(scratch.ok());
    const auto t0 = std::chrono::steady_clock::now();
    for (uint32_t v = 1; v <= 3; ++v) ASSERT_TRUE(scratch->Save(with_version(v)).ok());
    save_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 3;
    std::cout << "one save of a D = " << kDim << " model (" << fs::file_size(scratch->PathOf(1))
              << " bytes): " << save_s * 1e3 << " ms\n";
  }
  std::mt19937_64 rng(1234567);
  int stale_temporaries = 0, unacknowledged_loaded = 0;
  for (int round = 0; round < 30; ++round) {
    const std::string dir = dir_ + "/round-" + std::to_string(round);
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      auto store = ModelStore::Open(dir);
      if (!store.ok()) ::_exit(2);
      for (uint32_t v = 1;; ++v) {
        if (!store->Save(with_version(v)).ok()) ::_exit(3);
        if (::write(fds[1], &v, sizeof(v)) != sizeof(v)) ::_exit(4);
      }
    }
    ::close(fds[1]);
    // Up to ~6 saves in: the kill lands at every phase of a save (and sometimes before the first).
    const double delay_s = std::uniform_real_distribution<double>(0, 6 * save_s)(rng);
    std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
    uint32_t acked = 0, v = 0;
    while (::read(fds[0], &v, sizeof(v)) == sizeof(v)) {
      ASSERT_EQ(v, acked + 1);
      acked = v;
    }
    ::close(fds[0]);

    auto store = ModelStore::Open(dir);
    ASSERT_TRUE(store.ok());
    auto loaded = store->LoadLatest();
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    EXPECT_TRUE(loaded->rejected.empty()) << "round " << round << ": " << loaded->rejected[0];
    if (acked > 0) {
      ASSERT_TRUE(loaded->model.has_value()) << "round " << round;
    }
    if (loaded->model) {
      EXPECT_GE(loaded->model->version, acked) << "round " << round;
      EXPECT_LE(loaded->model->version, acked + 1) << "round " << round;
      if (loaded->model->version > acked) ++unacknowledged_loaded;
      ExpectSameModel(*loaded->model, with_version(loaded->model->version));
    }
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".tmp") ++stale_temporaries;
    fs::remove_all(dir);
  }
  std::cout << "kills: " << stale_temporaries << " left a stale temporary, " << unacknowledged_loaded
            << " had renamed a version not yet acknowledged\n";
}

}  // namespace
}  // namespace nrmc
