// Owning handle of a DDS entity (participant, topic, reader, writer,
// condition, waitset): dds_delete on destruction, move-only. Deleting a
// participant deletes its children; a child handle deleted afterwards just
// returns an error that is ignored.
#pragma once

#include <utility>

#include <dds/dds.h>

namespace nrmc::runtime {

class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t e) : e_(e) {}
  Entity(Entity&& o) noexcept : e_(std::exchange(o.e_, 0)) {}
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      Reset();
      e_ = std::exchange(o.e_, 0);
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  ~Entity() { Reset(); }

  dds_entity_t get() const { return e_; }
  explicit operator bool() const { return e_ > 0; }
  void Reset() {
    if (e_ > 0) dds_delete(e_);
    e_ = 0;
  }

 private:
  dds_entity_t e_ = 0;
};

}  // namespace nrmc::runtime
