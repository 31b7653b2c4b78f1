// The model store: every model version the manifold learner publishes, one
// file per version, so a restarted learner resumes from the latest good one.
//
// A directory of files model-<version, 10 digits>.nrmcm, each a record file
// (record_io.h, format "nrmc.model") holding exactly one record: a serialized
// nrmc.store.PersistedModel (idl/model_store.proto). Save writes a temporary
// file <name>.tmp next to the final one, fsyncs it, renames it over the final
// name and fsyncs the directory, so a final name only ever holds a complete
// file, even if the process is killed at any moment. Loading checks the
// framing, the CRC, the protobuf and then every field (sizes in 64 bits,
// finite values, orthonormal bases, descending eigenvalues, a rotation
// matrix, the version in the file against the one in the name); a file that
// fails is skipped for the next older one and reported, never deleted.
// Save refuses a model that loading would reject, so a saved version can
// always be restored.
//
// Versions: the caller chooses them. Pick a new version above every file
// present (Versions().back() + 1), not above the loaded one, or a rejected
// newer file kept for inspection would be overwritten.
//
// Thread-compatible: const methods may run concurrently; one process (one
// thread) saves into a directory at a time (two concurrent Saves of the same
// version would share the temporary file).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/incremental_pca.h"
#include "core/status.h"

namespace nrmc {
namespace store {
class PersistedModel;  // idl/model_store.proto
}  // namespace store

inline constexpr char kModelFileFormat[] = "nrmc.model";

struct StoredModel {
  uint32_t version = 0;
  int64_t created_unix_ns = 0;
  std::string origin;            // e.g. "learned from 1000 frames"
  uint64_t learned_frames = 0;
  double dt = 0;                 // frame interval of the training data (s), must be > 0 to save
  AppearanceModel model;
  Pose reference_pose = Pose::Identity();
  // Empty (mean of size 0): no incremental state; it and pca_options are then not stored.
  IncrementalPcaState pca;
  IncrementalPcaOptions pca_options;
};

class ModelStore {
 public:
  // Creates the directory (and parents) if needed. Errors name the directory.
  static Result<ModelStore> Open(const std::string& dir);

  // Writes model-<version>.nrmcm atomically (temporary file, fsync, rename,
  // directory fsync); only after Ok may the caller publish the version. An
  // existing file of the same version is replaced. Errors (nothing changed on
  // disk but a stale temporary file at worst; an error of the final directory
  // fsync leaves the new file in place but possibly not durable): an invalid
  // model, I/O errors naming the path.
  Status Save(const StoredModel& model);

  struct Loaded {
    std::optional<StoredModel> model;
    std::vector<std::string> rejected;  // "path: reason" for every newer file that was rejected
  };
  // The newest valid version; newer files that are corrupt or truncated are
  // listed in `rejected` (and left untouched) and the next older valid one is
  // used. Temporary files are ignored. No model files, or no directory: no
  // model, Ok. Errors: the directory cannot be listed.
  Result<Loaded> LoadLatest() const;

  // Versions of the model files present, ascending (empty if the directory cannot be listed).
  std::vector<uint32_t> Versions() const;
  // Path of the file of `version` (whether or not it exists).
  std::string PathOf(uint32_t version) const;
  const std::string& dir() const { return dir_; }

 private:
  explicit ModelStore(std::string dir) : dir_(std::move(dir)) {}
  Result<std::vector<uint32_t>> ListVersions() const;
  std::string dir_;
};

// "model-0000000003.nrmcm".
std::string ModelFileName(uint32_t version);
// The version of a model file name; nullopt for anything else (temporaries included).
std::optional<uint32_t> ParseModelFileName(const std::string& name);

// The on-disk form of a model (no checks; see FromProto).
store::PersistedModel ToProto(const StoredModel& model);
// Checks every field of `proto` and converts it; every error reads
// "<what>: <field> ..." (what: usually the file's path).
Result<StoredModel> FromProto(const store::PersistedModel& proto, const std::string& what);
// Reads and checks one model file; with `expected_version`, the version in the
// file must equal it. Errors begin with the path.
Result<StoredModel> ReadModelFile(const std::string& path, std::optional<uint32_t> expected_version);

}  // namespace nrmc
