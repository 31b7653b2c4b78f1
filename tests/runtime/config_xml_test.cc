// The loopback Cyclone configuration is stated twice: embedded in
// participant.cc (LoopbackConfigXml) and as deploy/cyclonedds-loopback.xml for
// ddsperf, tshark and tools. They must say the same thing.
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "runtime/participant.h"

namespace nrmc::runtime {
namespace {

// Removes `<?...?>` declarations, `<!-- ... -->` comments and whitespace
// between tags, and trims: what is left is the element structure and values.
std::string NormaliseXml(std::string xml) {
  xml = std::regex_replace(xml, std::regex(R"(<\?[\s\S]*?\?>)"), "");
  xml = std::regex_replace(xml, std::regex(R"(<!--[\s\S]*?-->)"), "");
  xml = std::regex_replace(xml, std::regex(R"(>\s+<)"), "><");
  const auto first = xml.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  const auto last = xml.find_last_not_of(" \t\r\n");
  return xml.substr(first, last - first + 1);
}

std::string ReadDeployFile() {
  const std::string path = std::string(NRMC_SOURCE_DIR) + "/deploy/cyclonedds-loopback.xml";
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool Contains(const std::string& s, const std::string& needle) { return s.find(needle) != std::string::npos; }

TEST(ConfigXmlTest, NormaliseStripsDeclarationCommentsAndWhitespace) {
  EXPECT_EQ(NormaliseXml("<?xml version=\"1.0\"?>\n<!-- a\n comment -->\n<A>\n  <B x=\"1\"/>\n  <C>v</C>\n</A>\n"),
            "<A><B x=\"1\"/><C>v</C></A>");
}

TEST(ConfigXmlTest, DeployFileMatchesTheEmbeddedConfiguration) {
  const std::string file = ReadDeployFile();
  ASSERT_FALSE(file.empty());
  const std::string deployed = NormaliseXml(file);
  const std::string embedded = NormaliseXml(LoopbackConfigXml());
  EXPECT_EQ(deployed, embedded) << "deploy/cyclonedds-loopback.xml and LoopbackConfigXml() (participant.cc) differ";
  EXPECT_EQ(deployed.rfind("<CycloneDDS>", 0), 0u) << deployed;
}

TEST(ConfigXmlTest, EmbeddedConfigurationIsLoopbackOnly) {
  const std::string& xml = LoopbackConfigXml();
  EXPECT_TRUE(Contains(xml, "<AllowMulticast>false</AllowMulticast>")) << xml;
  EXPECT_TRUE(Contains(xml, "NetworkInterface address=\"127.0.0.1\"")) << xml;
  EXPECT_TRUE(Contains(xml, "<Peer address=\"127.0.0.1\"/>")) << xml;
  EXPECT_TRUE(Contains(xml, "<ParticipantIndex>auto</ParticipantIndex>")) << xml;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(xml, m, std::regex(R"(<MaxAutoParticipantIndex>(\d+)</MaxAutoParticipantIndex>)")))
      << xml;
  const int max_index = std::stoi(m[1].str());
  EXPECT_GE(max_index, 20) << "five processes plus tools need more participant indices";
  // participant.h: kMaxDomainId is chosen so the highest domain's ports fit with these indices.
  EXPECT_LE(7400 + 250 * static_cast<int>(kMaxDomainId) + 10 + 2 * max_index, 65535);
}

}  // namespace
}  // namespace nrmc::runtime
