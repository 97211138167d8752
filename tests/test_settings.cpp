// The one table of run settings: the scene file and the command line accept exactly the same values,
// the docs' table is the table's own output, and the rules between settings hold on the final values.
#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "hmcrad/errors.hpp"
#include "hmcrad/scene.hpp"
#include "hmcrad/settings.hpp"

using namespace hmcrad;

namespace {

const std::string kFloorAndLight =
    "[[patch]]\nname = \"floor\"\norigin = [0, 0, 0]\nedge_u = [0, 0, 1]\nedge_v = [1, 0, 0]\n"
    "reflectance = [0.5, 0.5, 0.5]\n"
    "[[light]]\nname = \"lamp\"\norigin = [0, 1, 0]\nedge_u = [1, 0, 0]\nedge_v = [0, 0, 1]\npower = [1, 1, 1]\n";

// The scene file's verdict on `key = value`: "" when accepted, else the message.
std::string file_verdict(std::string_view key, const std::string& value) {
  try {
    parse_scene("[run]\n" + std::string(key) + " = " + value + "\n" + kFloorAndLight, "t.toml");
    return "";
  } catch (const InputError& e) {
    return e.what();
  }
}

// The command line's verdict on the same value typed after the flag.
std::string flag_verdict(const Setting& def, const std::string& text) {
  SettingValue v;
  return def.parse(text, v);
}

// The same value as the scene file writes it (strings quoted) and as a flag takes it.
struct Sample {
  std::string file, flag;
};

std::vector<Sample> samples(const Setting& def) {
  switch (def.type) {
    case SettingType::integer: {
      std::vector<Sample> out;
      for (std::int64_t x : {def.min_int, def.max_int}) out.push_back({std::to_string(x), std::to_string(x)});
      if (def.min_int > std::numeric_limits<std::int64_t>::min())
        out.push_back({std::to_string(def.min_int - 1), std::to_string(def.min_int - 1)});
      if (def.max_int < std::numeric_limits<std::int64_t>::max())
        out.push_back({std::to_string(def.max_int + 1), std::to_string(def.max_int + 1)});
      out.push_back({"1e3", "1e3"});
      out.push_back({"2.5", "2.5"});
      return out;
    }
    case SettingType::real: {
      std::vector<Sample> out;
      for (double x : {def.lo, def.hi, (def.lo + def.hi) / 2, def.lo - 1, def.hi + 1}) {
        std::ostringstream s;
        s.precision(17);
        s << x;
        std::string text = s.str();
        if (text.find_first_of(".e") == std::string::npos) text += ".0";  // TOML: a float, not an integer
        out.push_back({text, text});
      }
      out.push_back({"nan", "nan"});
      return out;
    }
    case SettingType::boolean: return {{"true", "true"}, {"false", "false"}};
    case SettingType::choice:
    case SettingType::text: {
      std::vector<Sample> out;
      for (std::string_view c : def.choices) out.push_back({"\"" + std::string(c) + "\"", std::string(c)});
      out.push_back({"\"nonsense\"", "nonsense"});
      return out;
    }
    case SettingType::stages: return {};
  }
  return {};
}

}  // namespace

TEST(Settings, FileAndFlagAcceptTheSameValues) {
  int compared = 0;
  for (const Setting& def : settings()) {
    if (!def.flag) continue;
    for (const Sample& s : samples(def)) {
      const bool file_ok = file_verdict(def.name, s.file).empty(), flag_ok = flag_verdict(def, s.flag).empty();
      EXPECT_EQ(file_ok, flag_ok) << def.name << " = " << s.file << ": file says '" << file_verdict(def.name, s.file)
                                  << "', flag says '" << flag_verdict(def, s.flag) << "'";
      ++compared;
    }
  }
  EXPECT_GT(compared, 50);  // every flag got its bounds tried
}

TEST(Settings, OutOfRangeIsRefusedByBoth) {
  const Setting& depth = *find_setting("grid_depth");
  EXPECT_NE(file_verdict("grid_depth", "13").find("must be in 0..12, got 13"), std::string::npos);
  EXPECT_EQ(flag_verdict(depth, "13"), "must be in 0..12, got 13");
  const Setting& confidence = *find_setting("confidence");
  EXPECT_NE(file_verdict("confidence", "1.0").find("must be in (0, 1)"), std::string::npos);
  EXPECT_NE(flag_verdict(confidence, "1").find("must be in (0, 1)"), std::string::npos);
}

TEST(Settings, FlagsTakeIntegralFloatsAndNameRangesNotDigits) {
  const Setting& photons = *find_setting("photons");
  SettingValue v;
  EXPECT_EQ(photons.parse("1e6", v), "");
  EXPECT_EQ(std::get<std::int64_t>(v), 1000000);
  // Beyond 64 bits: refused, and the message is the range and what was typed.
  EXPECT_EQ(photons.parse("99999999999999999999999", v), "must be in 1..1000000000000000, got 99999999999999999999999");
  EXPECT_NE(photons.parse("1.5", v).find("expected an integer"), std::string::npos);
  EXPECT_NE(photons.parse("", v).find("expected an integer"), std::string::npos);
  EXPECT_NE(find_setting("seed")->parse("-1", v).find("must be at least 0"), std::string::npos);
  EXPECT_NE(find_setting("method")->parse("multichanel", v).find("unknown part"), std::string::npos);
  EXPECT_EQ(find_setting("method")->parse("uniform", v), "");
}

TEST(Settings, EveryRunKeyIsInTheTable) {
  // Each key round-trips through the table's own get/set, so a row with a wrong member is caught.
  RunSettings s;
  for (const Setting& def : settings()) {
    const SettingValue before = def.get(s);
    def.set(s, before);
    EXPECT_EQ(def.get(s), before) << def.name;
    EXPECT_EQ(def.check(def.get(RunSettings{})), "") << def.name << ": its default is outside its own range";
  }
  EXPECT_EQ(find_setting("no_such_setting"), nullptr);
}

TEST(Settings, CombinationRules) {
  RunSettings s;
  s.min_depth = 5;
  s.max_depth = 3;
  EXPECT_NE(check_setting_combination(s, 1).find("min_depth 5 exceeds max_depth 3"), std::string::npos);
  s = RunSettings{};
  s.method = "uniform";
  s.grid_depth = 12;  // 22,369,621 nodes a patch
  EXPECT_NE(check_setting_combination(s, 1).find("more than max_nodes 4000000"), std::string::npos);
  s.max_nodes = 22369621;
  EXPECT_EQ(check_setting_combination(s, 1), "");
  EXPECT_NE(check_setting_combination(s, 2).find("needs 44739242 nodes"), std::string::npos);
}

TEST(Settings, DocsTableIsTheTablesOutput) {
  std::ifstream in(std::string(HMCRAD_SOURCE_DIR) + "/docs/scene-format.md");
  std::stringstream text;
  text << in.rdbuf();
  const std::string doc = text.str();
  const std::string begin = "<!-- settings table: generated by `hmcrad settings` -->\n", end = "<!-- end of settings table -->";
  const auto a = doc.find(begin), b = doc.find(end);
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  EXPECT_EQ(doc.substr(a + begin.size(), b - a - begin.size()), settings_markdown())
      << "docs/scene-format.md is out of date: paste the output of 'hmcrad settings' between its markers";
}
