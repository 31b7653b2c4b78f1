// Inventory parsing and validation (every rejection with file:line and the
// field), and the placement of a compose file's components on its hosts.
#include "launcher/inventory.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "config/config.h"

namespace nrmc::launcher {
namespace {

constexpr const char* kThreeHosts = R"(name: "lab"
domain_id: 42
host {
  name: "h1" address: "10.213.0.11" interface: "eth0" netns: "nrmc-t-h1"
  component: "camera-sim"
}
host { name: "h2" address: "10.213.0.12" interface: "eth0" netns: "nrmc-t-h2" }
host {
  name: "m3"
  address: "10.213.0.13"
  interface: "enp3s0"
  ssh: "nrmc@m3.lab"
  bin_dir: "/opt/nrmc/bin"
}
)";

// The error message of parsing `text` as "inv.pbtxt" (expects a failure).
std::string Error(const std::string& text) {
  const Result<deploy::Inventory> r = ParseInventory(text, "inv.pbtxt");
  EXPECT_FALSE(r.ok()) << "accepted:\n" << text;
  return r.ok() ? "" : r.status().message();
}

TEST(InventoryTest, ParsesHostsAndDefaults) {
  const Result<deploy::Inventory> r = ParseInventory(kThreeHosts, "inv.pbtxt");
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->host_size(), 3);
  EXPECT_EQ(r->domain_id(), 42u);
  EXPECT_EQ(r->max_auto_participant_index(), 60u);  // the loopback configuration's
  EXPECT_EQ(r->host(2).ssh(), "nrmc@m3.lab");
  EXPECT_TRUE(IsLocalHost(deploy::Host()));
  EXPECT_FALSE(IsLocalHost(r->host(0)));
  EXPECT_FALSE(IsLocalHost(r->host(2)));
  EXPECT_EQ(DefaultHostIndex(*r), 0);
}

TEST(InventoryTest, ParserErrorsHaveFileAndLine) {
  EXPECT_EQ(Error("host { name: \"h1\"\n  adress: \"10.0.0.1\" }\n").rfind("inv.pbtxt:2:", 0), 0u);
  EXPECT_NE(Error("domain_id: 231\nhost { name: \"h1\" address: \"10.0.0.1\" interface: \"eth0\" }\n")
                .find("inv.pbtxt:1: field domain_id = 231 is out of range [0, 230]"),
            std::string::npos);
  EXPECT_NE(Error("max_auto_participant_index: 200\nhost { name: \"h\" address: \"10.0.0.1\" interface: \"e\" }\n")
                .find("inv.pbtxt:1: field max_auto_participant_index = 200 is out of range [9, 119]"),
            std::string::npos);
}

TEST(InventoryTest, RejectsDuplicateNamesAndAddressesNamingBothLines) {
  EXPECT_EQ(Error("host { name: \"h1\" address: \"10.0.0.1\" interface: \"eth0\" }\n"
                  "host {\n  name: \"h1\"\n  address: \"10.0.0.2\" interface: \"eth0\" }\n"),
            "inv.pbtxt:3: field host[1].name: duplicate host 'h1' (first on line 1)");
  EXPECT_EQ(Error("host { name: \"h1\" address: \"10.0.0.1\" interface: \"eth0\" }\n"
                  "host { name: \"h2\"\n  address: \"10.0.0.1\" interface: \"eth0\" }\n"),
            "inv.pbtxt:3: field host[1].address: duplicate address 10.0.0.1 (also host 'h1') (first on line 1)");
  EXPECT_NE(Error("host { name: \"a\" address: \"10.0.0.1\" interface: \"e\" netns: \"n\" }\n"
                  "host { name: \"b\" address: \"10.0.0.2\" interface: \"e\" netns: \"n\" }\n")
                .find("inv.pbtxt:2: field host[1].netns: namespace 'n' is also host 'a'"),
            std::string::npos);
}

TEST(InventoryTest, RejectsBadAddresses) {
  for (const char* bad : {"10.0.0", "10.0.0.256", "010.0.0.1", "10.0.0.1 ", "host.lab", "::1", "1.2.3.4.5", ""}) {
    const std::string text =
        std::string("host {\n  name: \"h1\"\n  address: \"") + bad + "\"\n  interface: \"eth0\"\n}\n";
    EXPECT_NE(Error(text).find("inv.pbtxt:3: field host[0].address: '" + std::string(bad) + "' is not an IPv4 address"),
              std::string::npos)
        << bad;
  }
  EXPECT_NE(Error("host { name: \"h\" address: \"224.0.0.1\" interface: \"e\" }").find("is a multicast address"),
            std::string::npos);
  EXPECT_NE(Error("host { name: \"h\" address: \"0.0.0.0\" interface: \"e\" }").find("is not a host address"),
            std::string::npos);
  EXPECT_NE(Error("host { name: \"h\" address: \"255.255.255.255\" interface: \"e\" }").find("broadcast"),
            std::string::npos);
  EXPECT_NE(Error("host { name: \"a\" address: \"127.0.0.1\" interface: \"lo\" }\n"
                  "host { name: \"b\" address: \"10.0.0.2\" interface: \"eth0\" }\n")
                .find("inv.pbtxt:2: field host[1].address: mixes loopback and other addresses"),
            std::string::npos);
  EXPECT_TRUE(IsIpv4Address("192.168.1.254"));
  EXPECT_FALSE(IsIpv4Address("192.168.1"));
}

TEST(InventoryTest, RejectsIncompleteOrInconsistentHosts) {
  EXPECT_NE(Error("name: \"empty\"\n").find("inv.pbtxt: field host: no host"), std::string::npos);
  EXPECT_EQ(Error("host {\n address: \"10.0.0.1\" interface: \"eth0\" }\n"),
            "inv.pbtxt:1: field host[0]: missing name");
  EXPECT_NE(Error("host { name: \"h/1\" address: \"10.0.0.1\" interface: \"eth0\" }").find("is not a host name"),
            std::string::npos);
  EXPECT_EQ(Error("host { name: \"h1\" address: \"10.0.0.1\" }"),
            "inv.pbtxt:1: field host[0]: host 'h1' has no interface (e.g. eth0)");
  EXPECT_NE(Error("host { name: \"h\" address: \"10.0.0.1\" interface: \"averyveryverylongname\" }")
                .find("is not an interface name"),
            std::string::npos);
  EXPECT_NE(Error("host { name: \"h\" address: \"10.0.0.1\" interface: \"e\" ssh: \"u@h\" netns: \"n\" bin_dir: "
                  "\"/b\" }")
                .find("sets both ssh and netns"),
            std::string::npos);
  EXPECT_NE(Error("host { name: \"h\" address: \"10.0.0.1\" interface: \"e\" ssh: \"u@h\" }")
                .find("field host[0]: ssh host 'h' needs bin_dir"),
            std::string::npos);
  // An ssh target that would be an ssh option, or two users.
  for (const char* bad : {"-oProxyCommand=touch /tmp/x", "a@b@c", "user@", "host name"}) {
    EXPECT_NE(Error(std::string("host { name: \"h\" address: \"10.0.0.1\" interface: \"e\" ssh: \"") + bad +
                    "\" bin_dir: \"/b\" }")
                  .find("is not an ssh target"),
              std::string::npos)
        << bad;
  }
  EXPECT_NE(Error("host { name: \"h\" address: \"10.0.0.1\" interface: \"e\" ssh: \"h\" bin_dir: \"/b d\" }")
                .find("field host[0].bin_dir: '/b d' is not an absolute path"),
            std::string::npos);
  EXPECT_NE(Error("host { name: \"h\" address: \"10.0.0.1\" interface: \"e\" bin_dir: \"rel/bin\" }")
                .find("field host[0].bin_dir: 'rel/bin' is not an absolute path"),
            std::string::npos);
  EXPECT_NE(Error("host { name: \"h\" address: \"10.0.0.1\" interface: \"e\" work_dir: \"/tmp/x\" }")
                .find("work_dir is for ssh hosts"),
            std::string::npos);
  EXPECT_NE(Error("host { name: \"h\" address: \"10.0.0.1\" interface: \"e\" netns: \"../x\" }")
                .find("is not a namespace name"),
            std::string::npos);
}

TEST(InventoryTest, SpdpIntervalMustBeShorterThanTheLease) {
  const std::string host = "host { name: \"h\" address: \"10.0.0.1\" interface: \"e\" }\n";
  EXPECT_EQ(Error(host + "lease_duration_s: 3\nspdp_interval_s: 3\n"),
            "inv.pbtxt:3: field spdp_interval_s: must be shorter than lease_duration_s (3 s): a participant must "
            "announce itself within its lease");
  EXPECT_NE(Error(host + "lease_duration_s: 0.5\n").find("lease_duration_s"), std::string::npos);
  const Result<deploy::Inventory> ok = ParseInventory(host + "lease_duration_s: 3\nspdp_interval_s: 1\n", "inv.pbtxt");
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  EXPECT_EQ(ok->lease_duration_s(), 3);
}

TEST(InventoryTest, RejectsBadPlacementLists) {
  EXPECT_EQ(Error("host { name: \"h1\" address: \"10.0.0.1\" interface: \"e\"\n  component: \"camera-sim\"\n"
                  "  component: \"tracker\" }\n"),
            "inv.pbtxt:3: field host[0].component[1]: unknown component 'tracker' (known: camera-sim, "
            "feature-tracker, manifold-learner, predictor, servo-controller)");
  EXPECT_EQ(Error("host { name: \"h1\" address: \"10.0.0.1\" interface: \"e\"\n  component: \"predictor\" }\n"
                  "host { name: \"h2\" address: \"10.0.0.2\" interface: \"e\"\n  component: \"predictor\" }\n"),
            "inv.pbtxt:4: field host[1].component[0]: component 'predictor' is already placed on host 'h1' (first "
            "on line 2)");
  EXPECT_EQ(Error("default_host: \"h9\"\nhost { name: \"h1\" address: \"10.0.0.1\" interface: \"e\" }\n"),
            "inv.pbtxt:1: field default_host: names no host: 'h9'");
}

// The compose file of the placement tests; line 4 names an unknown host in
// the unknown-host variant.
constexpr const char* kCompose = R"(name: "placed"
component { name: "camera-sim" host: "h2" }
component { name: "feature-tracker" }
component { name: "manifold-learner" host: "local" }
component { name: "predictor" }
component { name: "servo-controller" enabled: false }
)";

TEST(InventoryTest, PlacesComponentsByComposeThenInventoryThenDefault) {
  const Result<deploy::Inventory> inv = ParseInventory(std::string(kThreeHosts) + "default_host: \"m3\"\n", "inv");
  ASSERT_TRUE(inv.ok()) << inv.status().message();
  const Result<config::Compose> compose = config::ParseCompose(kCompose, "c.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  const auto placed = PlaceComponents(*inv, *compose, kCompose, "c.pbtxt");
  ASSERT_TRUE(placed.ok()) << placed.status().message();
  EXPECT_EQ(placed->at("camera-sim"), 1);        // the compose's host wins over the inventory's list (h1)
  EXPECT_EQ(placed->at("feature-tracker"), 2);   // default_host
  EXPECT_EQ(placed->at("manifold-learner"), 2);  // "local": the default host
  EXPECT_EQ(placed->at("predictor"), 2);
  EXPECT_EQ(placed->at("servo-controller"), 2);  // disabled components are placed (and checked) too
  EXPECT_EQ(DefaultHostIndex(*inv), 2);

  // Without default_host: the first host; the inventory's list places camera-sim.
  const Result<deploy::Inventory> plain = ParseInventory(kThreeHosts, "inv");
  ASSERT_TRUE(plain.ok());
  const std::string text = "component { name: \"camera-sim\" }\ncomponent { name: \"predictor\" host: \"h2\" }\n";
  const Result<config::Compose> c2 = config::ParseCompose(text, "c2.pbtxt");
  ASSERT_TRUE(c2.ok()) << c2.status().message();
  const auto p2 = PlaceComponents(*plain, *c2, text, "c2.pbtxt");
  ASSERT_TRUE(p2.ok()) << p2.status().message();
  EXPECT_EQ(p2->at("camera-sim"), 0);
  EXPECT_EQ(p2->at("predictor"), 1);
}

TEST(InventoryTest, UnknownHostInTheComposeNamesItsLine) {
  const Result<deploy::Inventory> inv = ParseInventory(kThreeHosts, "inv");
  ASSERT_TRUE(inv.ok());
  std::string text = kCompose;
  text.replace(text.find("host: \"local\""), 13, "host: \"h9\"");
  const Result<config::Compose> compose = config::ParseCompose(text, "c.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  const auto placed = PlaceComponents(*inv, *compose, text, "c.pbtxt");
  ASSERT_FALSE(placed.ok());
  EXPECT_EQ(placed.status().message(),
            "c.pbtxt:4: field component[2].host: unknown host 'h9' for manifold-learner (inventory hosts: h1, h2, m3)");
  // Without the text (no locations) the message still names the field.
  const auto unlocated = PlaceComponents(*inv, *compose, "", "c.pbtxt");
  ASSERT_FALSE(unlocated.ok());
  EXPECT_EQ(unlocated.status().message().rfind("c.pbtxt: field component[2].host: unknown host 'h9'", 0), 0u);
}

TEST(InventoryTest, AHostNamedLocalIsAHost) {
  const Result<deploy::Inventory> inv = ParseInventory(
      "host { name: \"a\" address: \"127.0.0.1\" interface: \"lo\" }\n"
      "host { name: \"local\" address: \"127.0.0.2\" interface: \"lo\" }\n",
      "inv");
  ASSERT_TRUE(inv.ok()) << inv.status().message();
  const Result<config::Compose> compose = config::ParseCompose(kCompose, "c.pbtxt");
  ASSERT_TRUE(compose.ok());
  std::string text = kCompose;
  text.replace(text.find("host: \"h2\""), 10, "host: \"a\"");
  const Result<config::Compose> c = config::ParseCompose(text, "c.pbtxt");
  ASSERT_TRUE(c.ok());
  const auto placed = PlaceComponents(*inv, *c, text, "c.pbtxt");
  ASSERT_TRUE(placed.ok()) << placed.status().message();
  EXPECT_EQ(placed->at("manifold-learner"), 1);
  EXPECT_EQ(placed->at("predictor"), 0);
}

// The example inventories in deploy/ are valid (tests/launcher/ → the source tree).
TEST(InventoryTest, ExamplesInDeployAreValid) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(NRMC_SOURCE_DIR) / "deploy";
  int examples = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("inventory-", 0) != 0 || entry.path().extension() != ".pbtxt") continue;
    ++examples;
    const Result<deploy::Inventory> r = LoadInventory(entry.path().string());
    EXPECT_TRUE(r.ok()) << r.status().message();
    // Every multi-host example runs secured (docs/design.md, "Security").
    EXPECT_TRUE(r.ok() && r->security()) << name << " has no security: true";
  }
  EXPECT_GE(examples, 2) << "no deploy/inventory-*.pbtxt in " << dir;
  const Result<deploy::Inventory> two = LoadInventory((dir / "inventory-two-machines.pbtxt").string());
  ASSERT_TRUE(two.ok()) << two.status().message();
  const Result<config::Compose> compose = config::ParseCompose(
      "component { name: \"camera-sim\" }\n"
      "component { name: \"predictor\" }\n",
      "c");
  ASSERT_TRUE(compose.ok());
  const auto placed = PlaceComponents(*two, *compose, "", "c");
  ASSERT_TRUE(placed.ok()) << placed.status().message();
  EXPECT_EQ(placed->at("camera-sim"), 0);  // listed on m1
  EXPECT_EQ(placed->at("predictor"), 1);   // default_host m2
}

}  // namespace
}  // namespace nrmc::launcher
