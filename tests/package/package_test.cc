// The installed package (docs/design.md, "Installed layout"), judged by the
// tools a user has: `cmake --install` into a temporary prefix, then a project
// outside the tree (tests/package/consumer) configured with find_package(nrmc)
// and built, and the same program built with `pkg-config --cflags --libs nrmc`;
// as root, `cpack -G DEB`, `apt-get install ./nrmc_*.deb` (nothing else to
// install: deploy/install.sh has every dependency), the installed nrmc-launch
// on /usr/share/nrmc/compose/oscillatory.pbtxt, then `apt-get remove nrmc`
// (also when the test fails). DDS domains 30..39.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "process_util.h"

namespace nrmc::itest {
namespace {

namespace fs = std::filesystem;

// Runs argv with OUTPUT in failure messages.
RunResult Step(const std::vector<std::string>& argv, double timeout_s) {
  RunResult r = RunCommand(argv, timeout_s);
  std::string line;
  for (const std::string& a : argv) line += a + " ";
  std::printf("[package] %s-> exit %d after %.1f s\n", line.c_str(), r.exit_code, r.seconds);
  return r;
}

TEST(PackageTest, ConsumerOutsideTheTreeBuildsAgainstTheInstalledPackage) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const fs::path prefix = tmp / "prefix";
  const RunResult install = Step({NRMC_CMAKE_COMMAND, "--install", BuildDir(), "--prefix", prefix.string()}, 300);
  ASSERT_EQ(install.exit_code, 0) << install.output;
  for (const char* file :
       {"bin/nrmc-launch", "bin/nrmc-camera-sim", "bin/nrmc-feature-tracker", "bin/nrmc-manifold-learner",
        "bin/nrmc-predictor", "bin/nrmc-servo-controller", "bin/nrmc-monitor", "bin/nrmc-record", "bin/nrmc-replay",
        "bin/nrmc-bridge", "share/nrmc/compose/oscillatory.pbtxt", "share/nrmc/idl/camera.idl",
        "share/nrmc/cyclonedds-loopback.xml",
        "share/nrmc/security-pki.sh", "share/doc/nrmc/README.md", "include/nrmc/core/subspace.h",
        "include/nrmc/runtime/topic_table.h", "include/nrmc/camera.h", "include/nrmc/config.pb.h",
        "lib/libnrmc_core.a", "lib/cmake/nrmc/nrmcConfig.cmake", "lib/cmake/nrmc/nrmcConfigVersion.cmake",
        "lib/pkgconfig/nrmc.pc"})
    EXPECT_TRUE(fs::exists(prefix / file)) << file << " not installed";
  // Relocatable: nothing installed points back into the tree.
  for (const char* file : {"lib/cmake/nrmc/nrmcTargets.cmake", "lib/pkgconfig/nrmc.pc"}) {
    const std::string text = ReadFile((prefix / file).string());
    EXPECT_EQ(text.find(SourceDir()), std::string::npos) << file << " names the source tree:\n" << text;
    EXPECT_EQ(text.find(BuildDir()), std::string::npos) << file << " names the build tree:\n" << text;
  }

  // find_package(nrmc): configure, build, run.
  const fs::path build = tmp / "consumer-build";
  const RunResult configure =
      Step({NRMC_CMAKE_COMMAND, "-S", SourceDir() + "/tests/package/consumer", "-B", build.string(), "-G",
           NRMC_CMAKE_GENERATOR, "-DCMAKE_BUILD_TYPE=Release", "-DCMAKE_CXX_COMPILER=" NRMC_CXX_COMPILER,
           "-DCMAKE_PREFIX_PATH=" + prefix.string()},
          120);
  ASSERT_EQ(configure.exit_code, 0) << configure.output;
  const RunResult built = Step({NRMC_CMAKE_COMMAND, "--build", build.string()}, 300);
  ASSERT_EQ(built.exit_code, 0) << built.output;
  const RunResult ran = Step({(build / "consumer").string()}, 30);
  EXPECT_EQ(ran.exit_code, 0) << ran.output;
  EXPECT_NE(ran.output.find("consumer: ok k=1 lambda_1=5.000000 nrmc/camera/image nrmc::camera::Image"),
            std::string::npos)
      << ran.output;

  // pkg-config --cflags --libs nrmc: the same program with the compiler alone.
  const fs::path exe = tmp / "consumer-pc";
  const std::string command = "PKG_CONFIG_PATH='" + (prefix / "lib/pkgconfig").string() + "' && export PKG_CONFIG_PATH && " +
                              "flags=$(pkg-config --cflags --libs nrmc) && '" NRMC_CXX_COMPILER "' -std=c++20 -O1 '" +
                              SourceDir() + "/tests/package/consumer/consumer.cc' $flags -o '" + exe.string() + "'";
  const RunResult compiled = Step({"/bin/sh", "-c", command}, 300);
  ASSERT_EQ(compiled.exit_code, 0) << compiled.output;
  const RunResult ran_pc = Step({exe.string()}, 30);
  EXPECT_EQ(ran_pc.exit_code, 0) << ran_pc.output;
  EXPECT_NE(ran_pc.output.find("consumer: ok k=1"), std::string::npos) << ran_pc.output;
}

// dpkg's status of a package ("install ok installed", "" when unknown).
std::string PackageStatus(const std::string& package) {
  const RunResult r = RunCommand({"/usr/bin/dpkg-query", "-W", "-f=${Status}", package}, 30);
  return r.exit_code == 0 ? r.output : "";
}

// As root: builds the .deb, installs it, runs it, removes it. TearDown removes it whatever
// happened after the install began, so the machine is left as it was.
class DebPackageTest : public testing::Test {
 protected:
  void SetUp() override {
    if (geteuid() != 0) GTEST_SKIP() << "needs root (apt-get install); CI runs as root";
    if (!fs::exists("/usr/bin/apt-get") || !fs::exists("/usr/bin/dpkg-query"))
      GTEST_SKIP() << "no apt-get/dpkg-query: not a Debian system";
    if (PackageStatus("nrmc").find("installed") != std::string::npos || fs::exists("/usr/bin/nrmc-launch"))
      GTEST_SKIP() << "nrmc is installed on this machine (dpkg -s nrmc) and the test would replace it; "
                      "remove it first (apt-get remove nrmc)";
    setenv("DEBIAN_FRONTEND", "noninteractive", 1);
  }
  void TearDown() override {
    if (!install_attempted_) return;
    const std::string status = PackageStatus("nrmc");
    if (!status.empty() && status.find("not-installed") == std::string::npos) {  // dpkg knows it: installed or half
      const RunResult removed = Step({"/usr/bin/apt-get", "remove", "-y", "nrmc"}, 300);
      EXPECT_EQ(removed.exit_code, 0) << removed.output;
    }
    EXPECT_EQ(PackageStatus("nrmc").find("ok installed"), std::string::npos) << PackageStatus("nrmc");
    EXPECT_FALSE(fs::exists("/usr/bin/nrmc-launch"));
    EXPECT_FALSE(fs::exists("/usr/share/nrmc"));
  }
  bool install_attempted_ = false;
};

TEST_F(DebPackageTest, InstallsWithAptRunsTheDefaultComposeFileAndRemoves) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const RunResult packed =
      Step({NRMC_CPACK_COMMAND, "-G", "DEB", "--config", BuildDir() + "/CPackConfig.cmake", "-B", tmp / "deb"},
          900);
  ASSERT_EQ(packed.exit_code, 0) << packed.output;
  std::vector<fs::path> debs;
  for (const auto& entry : fs::directory_iterator(tmp / "deb"))
    if (std::regex_match(entry.path().filename().string(), std::regex("nrmc_[0-9.]+_[a-z0-9]+\\.deb")))
      debs.push_back(entry.path());
  ASSERT_EQ(debs.size(), 1u) << packed.output;
  const std::string deb = debs[0].string();
  std::printf("[package] %s: %.1f MB\n", deb.c_str(), static_cast<double>(fs::file_size(deb)) / 1e6);

  // Its dependencies: the shared libraries' packages (dpkg-shlibdeps) and iceoryx.
  const RunResult fields = Step({"/usr/bin/dpkg-deb", "-f", deb, "Package", "Version", "Maintainer", "Depends"}, 30);
  ASSERT_EQ(fields.exit_code, 0) << fields.output;
  std::printf("[package] %s", fields.output.c_str());
  EXPECT_NE(fields.output.find("Package: nrmc\n"), std::string::npos) << fields.output;
  EXPECT_NE(fields.output.find("Version: " NRMC_VERSION "\n"), std::string::npos) << fields.output;
  for (const char* dependency : {"iceoryx", "libddsc0debian", "libprotobuf", "libopenblas0", "libc6"})
    EXPECT_NE(fields.output.find(dependency), std::string::npos) << "Depends lacks " << dependency << ":\n"
                                                                 << fields.output;

  // Nothing to fetch: apt's plan installs nrmc alone (deploy/install.sh has every dependency).
  const RunResult plan = Step({"/usr/bin/apt-get", "install", "-s", "--no-install-recommends", deb}, 120);
  ASSERT_EQ(plan.exit_code, 0) << plan.output;
  std::vector<std::string> installs;
  static const std::regex inst("^Inst (\\S+)");
  std::istringstream lines(plan.output);
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    if (std::regex_search(line, m, inst)) installs.push_back(m[1]);
  }
  EXPECT_EQ(installs, std::vector<std::string>{"nrmc"}) << "apt would install more than nrmc:\n" << plan.output;

  install_attempted_ = true;
  const RunResult installed =
      Step({"/usr/bin/apt-get", "install", "-y", "--no-install-recommends", deb}, 300);
  ASSERT_EQ(installed.exit_code, 0) << installed.output;
  ASSERT_NE(PackageStatus("nrmc").find("install ok installed"), std::string::npos) << installed.output;

  // The installed launcher runs the installed components on the installed compose file.
  const fs::path out = tmp / "run";
  const RunResult run = Step({"/usr/bin/nrmc-launch", "/usr/share/nrmc/compose/oscillatory.pbtxt", "--domain", "30",
                             "--out", out.string(), "--quiet", "--timeout", "180"},
                            210);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const std::string summary = ReadFile((out / "summary.json").string());
  const std::optional<double> rho = JsonNumber(summary, "ratio");
  ASSERT_TRUE(rho.has_value()) << summary;
  EXPECT_TRUE(std::isfinite(*rho)) << summary;
  EXPECT_LT(*rho, 0.05) << summary;
  std::printf("[package] installed nrmc-launch: rho %.11g\n", *rho);
}

}  // namespace
}  // namespace nrmc::itest
