#pragma once
// The settings of a run, and the one table that defines them.
//
// Every setting is defined once, by one row of the table in src/settings.cpp: name, type, range,
// default (the member initialiser below) and help. From that table come the scene file's [run] keys
// (with their FILE:LINE:COLUMN errors and did-you-mean), the `hmcrad run` flags, the results file's
// /run attributes, the resume check (a resume must match every setting that affects the result) and
// the table in docs/scene-format.md (`hmcrad settings --markdown`; a test keeps the two equal).
//
// To add a setting: a field here (its default is the member initialiser) and a row in kSettings in
// src/settings.cpp. Nothing else needs to know about it.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace hmcrad {

// One subdivision stage: test a node once its hits reach `hits`; split if a preview child differs
// from it by more than `threshold` (relative).
struct Stage {
  std::uint64_t hits = 4800;
  double threshold = 0.06;
  bool operator==(const Stage&) const = default;
};

// How photons lose energy at diffuse surfaces.
enum class Absorption {
  suppressed,  // weight *= reflectance, Russian roulette below the weight threshold (the paper)
  pattanaik,   // reflect with probability mean(reflectance), absorb otherwise (Pattanaik & Mudur)
};

struct RunSettings {
  std::uint64_t photons = 1000000;
  std::uint64_t seed = 1;
  std::string method = "variance+multistage";
  int grid_depth = 5;                    // uniform method: 2^d x 2^d cells per patch
  int max_depth = 12;                    // quad-tree depth limit (root = 0)
  int min_depth = 2;                     // adaptive methods: the current layer starts at this depth (README)
  std::uint64_t max_nodes = 4000000;     // quad-tree node limit over all patches
  double roulette_weight = 0.1;          // Russian roulette below this max-channel weight (relative to emission)
  bool roulette = true;
  Absorption absorption = Absorption::suppressed;
  int max_path_length = 1000;            // bounces; photons ended here are counted and reported
  std::vector<Stage> stages;             // the multistage table; empty = derive from defaults
  double confidence = 0.1;               // for the variance criterion and derived stage tables
  bool retest_after_last_stage = true;   // test again at every multiple of the last stage's hits
  std::uint64_t epoch_photons = 0;       // 0 = automatic
};

enum class SettingType { integer, real, boolean, choice, text, stages };

// A setting's value on its way in (from a file or a flag) or out (to a file or a message).
using SettingValue = std::variant<std::int64_t, double, bool, std::string, std::vector<Stage>>;

struct Setting {
  std::string_view name;  // [run] key and /run attribute; the flag is --name with '-' for '_'
  SettingType type = SettingType::integer;
  std::int64_t min_int = 0, max_int = 0;       // integer: the closed range min_int..max_int
  double lo = 0, hi = 0;                       // real: the range, each end open or closed
  bool lo_open = false, hi_open = false;
  std::span<const std::string_view> choices;   // choice: the accepted words
  std::string_view valid_text;                 // text: the accepted values, in words
  std::string_view help;
  char short_flag = 0;                         // e.g. 'n' for -n
  bool flag = true;                            // also a flag of `hmcrad run`
  bool fixed_on_resume = true;                 // affects the result: a resume must keep it
  // text: a further check of the value ("" = valid, else what is wrong and what is accepted).
  std::string (*check_text)(const std::string&) = nullptr;
  SettingValue (*get)(const RunSettings&) = nullptr;
  void (*set)(RunSettings&, const SettingValue&) = nullptr;

  std::string flag_name() const;                 // "--grid-depth"
  std::string type_name() const;                 // "integer", "number", ...
  std::string valid() const;                     // "0..12", "(0, 1]", "suppressed, pattanaik"
  std::string check(const SettingValue& v) const;  // "" when valid, else "must be in 0..12, got 13"
  std::string format(const SettingValue& v) const;
  // A flag's text: integers may be written as integral floats (1e6), as in the scene file; a word
  // for booleans (true/false). Returns the error (without the flag's name) or "".
  std::string parse(const std::string& text, SettingValue& out) const;
};

// Every setting, in the order of the docs' table.
std::span<const Setting> settings();
const Setting* find_setting(std::string_view name);  // by [run] key; nullptr when unknown

// Rules between settings, checked on the final values (scene file and flags together): "" or what
// is wrong, naming the settings.
std::string check_setting_combination(const RunSettings& s, std::size_t patch_count);

// The docs' table of settings (Markdown), generated from the table.
std::string settings_markdown();

}  // namespace hmcrad
