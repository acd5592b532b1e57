// docs/parameters.md is the generated text of the parameter tables, every cell
// configuration field has a row, and the parameter names the API and its docs give as
// examples exist.

#include <gtest/gtest.h>

#include <cctype>
#include <fstream>
#include <set>
#include <sstream>

#include "service/config.hpp"
#include "tests/field_count.hpp"
#include "vision/detect/detect_params.hpp"

namespace stevedore::service {
namespace {

using testing::FieldCount;

template <typename P>
size_t Members(const ParamTable<P>& table) {
  std::set<std::string> out;
  for (const ParamRow<P>& r : table) out.insert(r.member);
  return out.size();
}

TEST(ParametersDoc, CommittedFileIsTheGeneratedText) {
  std::ifstream in(std::string(STEVEDORE_SOURCE_DIR) + "/docs/parameters.md");
  ASSERT_TRUE(in) << "docs/parameters.md missing";
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(), ParametersMarkdown())
      << "regenerate: build/apps/stevedored/stevedored --parameters-markdown > "
         "docs/parameters.md";
}

TEST(ParametersDoc, EveryCellFieldHasARow) {
  EXPECT_EQ(Members(ServerParamTable()), FieldCount<ServerConfig>());
  EXPECT_EQ(Members(SourceParamTable()), FieldCount<SourceConfig>());
  EXPECT_EQ(Members(OutputParamTable()), FieldCount<OutputConfig>());
  EXPECT_EQ(Members(PlcParamTable()), FieldCount<PlcConfig>());
  EXPECT_EQ(Members(RecordingParamTable()), FieldCount<record::RecorderParams>());
  // detect and parameter_sets have the detection table (vision/detect/detect_params.hpp).
  EXPECT_EQ(Members(CellParamTable()) + 2, FieldCount<CellConfig>());
  const CellConfig defaults;
  for (const ParamRow<CellConfig>& r : CellParamTable()) {
    SCOPED_TRACE(r.name);
    EXPECT_FALSE(r.description.empty());
    EXPECT_TRUE(CheckRow(r, defaults, "").ok());
  }
}

TEST(ParametersDoc, ExampleParameterNamesExist) {
  std::set<std::string> names, stages;
  for (const DetectParamInfo& p : ListDetectParams(DetectParams{})) {
    names.insert(p.name);
    stages.insert(p.name.substr(0, p.name.find('.')));
  }
  // Every "stage.field" (optionally "detect.stage.field") whose stage is a detection stage,
  // not itself the tail of a longer dotted name ("parameter_sets.night.post.x" is an example
  // of an unknown field): a renamed or invented name in an example is a user's first error.
  // Old names that still parse (CanonicalDetectParamName) count as known; wildcards and
  // file names do not count as names.
  for (const char* file : {"proto/stevedore/v1/service.proto", "service/config.hpp", "docs/api.md",
                           "docs/configuration.md", "README.md"}) {
    std::ifstream in(std::string(STEVEDORE_SOURCE_DIR) + "/" + file);
    ASSERT_TRUE(in) << file;
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      const auto word = [&](size_t i) {
        return i < line.size() &&
               (std::isalnum(static_cast<unsigned char>(line[i])) || line[i] == '_');
      };
      for (size_t i = 0; i < line.size(); ++i) {
        if (!word(i) || (i > 0 && (word(i - 1) || line[i - 1] == '.'))) continue;
        size_t j = i;
        while (j < line.size() && (word(j) || (line[j] == '.' && word(j + 1)))) ++j;
        std::string token = line.substr(i, j - i);
        const bool wildcard = j < line.size() && line[j] == '*';  // "post.groove_*"
        i = j;
        if (token.rfind("detect.", 0) == 0) token = token.substr(7);
        const size_t dot = token.find('.');
        if (wildcard || dot == std::string::npos || !stages.count(token.substr(0, dot))) continue;
        if (token.substr(dot) == ".proto") continue;  // geometry.proto, a file
        EXPECT_TRUE(names.count(CanonicalDetectParamName(token)))
            << file << ":" << n << ": '" << token << "' is no detection parameter";
      }
    }
  }
}

}  // namespace
}  // namespace stevedore::service
