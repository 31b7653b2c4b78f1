// A fresh directory per test (mkdtemp under gtest's TempDir), removed after
// it: the storage tests' fixture base.
#pragma once

#include <stdlib.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace nrmc {

class ScratchDirTest : public ::testing::Test {
 protected:
  explicit ScratchDirTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    std::string mkdtemp_pattern = ::testing::TempDir() + prefix_ + "_XXXXXX";  // mkdtemp fills in the X's
    ASSERT_NE(::mkdtemp(mkdtemp_pattern.data()), nullptr);
    dir_ = mkdtemp_pattern;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }

  std::string dir_;

 private:
  std::string prefix_;
};

}  // namespace nrmc
