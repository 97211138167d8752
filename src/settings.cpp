// The table of run settings (see include/hmcrad/settings.hpp): each setting's one definition, and the
// checks, parsing and formatting every reader and writer of settings shares.
#include "hmcrad/settings.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "hmcrad/errors.hpp"
#include "hmcrad/refine.hpp"

namespace hmcrad {

namespace {

constexpr std::int64_t kMaxInt = std::numeric_limits<int>::max();
constexpr std::int64_t kMaxInt64 = std::numeric_limits<std::int64_t>::max();
// 10^15 photons take about 25 years on one core (1.3 M photons/s): a larger count is a slip of the
// keyboard, and one near 2^64 would run forever.
constexpr std::int64_t kMaxPhotons = 1000000000000000;
// Node ids are int32 (include/hmcrad/quadtree.hpp).
constexpr std::int64_t kMaxNodes = std::numeric_limits<std::int32_t>::max();
constexpr std::string_view kAbsorptions[] = {"suppressed", "pattanaik"};

// ---- storing a field of RunSettings as a SettingValue and back ----------------------------------

template <class T> SettingValue to_value(const T& v) {
  if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, double> || std::is_same_v<T, std::string> ||
                std::is_same_v<T, std::vector<Stage>>)
    return v;
  else if constexpr (std::is_same_v<T, Absorption>)
    return std::string(kAbsorptions[std::size_t(v)]);
  else
    return static_cast<std::int64_t>(v);
}

template <class T> T from_value(const SettingValue& v) {
  if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, double> || std::is_same_v<T, std::string> ||
                std::is_same_v<T, std::vector<Stage>>)
    return std::get<T>(v);
  else if constexpr (std::is_same_v<T, Absorption>)
    return std::get<std::string>(v) == "pattanaik" ? Absorption::pattanaik : Absorption::suppressed;
  else
    return static_cast<T>(std::get<std::int64_t>(v));
}

template <auto Member> Setting field(std::string_view name, SettingType type, std::string_view help) {
  using T = std::remove_cvref_t<decltype(RunSettings{}.*Member)>;
  Setting s;
  s.name = name;
  s.type = type;
  s.help = help;
  s.get = [](const RunSettings& r) { return to_value(r.*Member); };
  s.set = [](RunSettings& r, const SettingValue& v) { r.*Member = from_value<T>(v); };
  return s;
}

template <auto Member>
Setting integer(std::string_view name, std::int64_t lo, std::int64_t hi, std::string_view help) {
  Setting s = field<Member>(name, SettingType::integer, help);
  s.min_int = lo, s.max_int = hi;
  return s;
}

template <auto Member>
Setting real(std::string_view name, double lo, bool lo_open, double hi, bool hi_open, std::string_view help) {
  Setting s = field<Member>(name, SettingType::real, help);
  s.lo = lo, s.hi = hi, s.lo_open = lo_open, s.hi_open = hi_open;
  return s;
}

Setting with_short(Setting s, char c) { return s.short_flag = c, s; }
Setting free_on_resume(Setting s) { return s.fixed_on_resume = false, s; }
Setting file_only(Setting s) { return s.flag = false, s; }

std::string check_method(const std::string& method) {
  if (method == "uniform") return "";
  try {
    parse_criterion(method, RunSettings{});
    return "";
  } catch (const InputError& e) {
    return e.what();
  }
}

Setting method_setting() {
  Setting s = field<&RunSettings::method>(
      "method", SettingType::text,
      "subdivision method: `uniform` (an a-priori grid of `grid_depth`) or an adaptive criterion "
      "(docs/criteria.md)");
  s.short_flag = 'm';
  s.valid_text = "`uniform`; `count`, `multichannel` or `variance`, each optionally `+multistage`; `variance` also `+linear` or `+curvature` (opt-in curvature test)";
  s.check_text = check_method;
  return s;
}

Setting absorption_setting() {
  Setting s = field<&RunSettings::absorption>(
      "absorption", SettingType::choice,
      "suppressed: weight *= reflectance, roulette below the weight threshold; pattanaik: reflect with "
      "probability mean(reflectance), absorb otherwise");
  s.choices = kAbsorptions;
  return s;
}

// THE TABLE. One row per setting; the order is the docs' order. Adding a setting: a field in
// RunSettings (include/hmcrad/settings.hpp) with its default, and a row here.
const std::vector<Setting>& table() {
  static const std::vector<Setting> rows = {
      free_on_resume(with_short(
          integer<&RunSettings::photons>("photons", 1, kMaxPhotons,
                                         "photons to trace in total (a resume may extend or shorten the run)"),
          'n')),
      with_short(integer<&RunSettings::seed>("seed", 0, kMaxInt64, "random seed: photon i draws from Philox(seed, i)"),
                 's'),
      method_setting(),
      integer<&RunSettings::grid_depth>("grid_depth", 0, 12, "uniform method: 2^d x 2^d cells per patch"),
      integer<&RunSettings::max_depth>("max_depth", 0, 20, "quad-tree depth limit (root = 0)"),
      integer<&RunSettings::min_depth>(
          "min_depth", 0, 8,
          "adaptive methods: the largest patch's current layer starts at this depth (pre-split to 4^min_depth cells "
          "before photon 0); every other patch starts at the depth whose cells come closest in area to those, never "
          "deeper (docs/triangle-elements.md, \"Start depth\")"),
      integer<&RunSettings::max_nodes>("max_nodes", 1, kMaxNodes,
                                       "quad-tree node limit over all patches (also bounds the uniform grid)"),
      real<&RunSettings::roulette_weight>("roulette_weight", 0, true, 1, false,
                                          "Russian roulette below this max-channel weight, relative to the emitted weight"),
      field<&RunSettings::roulette>("roulette", SettingType::boolean, "whether Russian roulette is used"),
      absorption_setting(),
      integer<&RunSettings::max_path_length>("max_path_length", 1, kMaxInt,
                                             "bounces after which a photon is ended (and counted)"),
      file_only(field<&RunSettings::stages>(
          "stages", SettingType::stages,
          "the multistage table: test a node once its hits reach `hits`, split if a preview child differs by more "
          "than `threshold` (relative); [] = derived")),
      real<&RunSettings::confidence>("confidence", 0, true, 1, true,
                                     "for the variance criterion (k = 1/sqrt(confidence)) and derived stage tables"),
      field<&RunSettings::retest_after_last_stage>("retest_after_last_stage", SettingType::boolean,
                                                   "test again at every multiple of the last stage's hits"),
      integer<&RunSettings::epoch_photons>("epoch_photons", 0, kMaxPhotons,
                                           "photons per epoch between subdivision decisions; 0 = automatic (growing)"),
  };
  return rows;
}

std::string number(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

// Parses all of `text` as a double; false on trailing characters or nothing at all.
bool whole_double(const std::string& text, double& out) {
  if (text.empty() || std::isspace(static_cast<unsigned char>(text[0]))) return false;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size();
}

}  // namespace

std::span<const Setting> settings() { return table(); }

const Setting* find_setting(std::string_view name) {
  for (const Setting& s : table())
    if (s.name == name) return &s;
  return nullptr;
}

std::string Setting::flag_name() const {
  std::string f = "--" + std::string(name);
  std::replace(f.begin(), f.end(), '_', '-');
  return f;
}

std::string Setting::type_name() const {
  switch (type) {
    case SettingType::integer: return "integer";
    case SettingType::real: return "number";
    case SettingType::boolean: return "boolean";
    case SettingType::choice:
    case SettingType::text: return "string";
    case SettingType::stages: return "array of [hits, threshold]";
  }
  return "";
}

std::string Setting::valid() const {
  switch (type) {
    case SettingType::integer:
      return max_int == kMaxInt64 ? ">= " + std::to_string(min_int)
                                  : std::to_string(min_int) + ".." + std::to_string(max_int);
    case SettingType::real:
      return std::string(lo_open ? "(" : "[") + number(lo) + ", " + number(hi) + (hi_open ? ")" : "]");
    case SettingType::boolean: return "true, false";
    case SettingType::choice: {
      std::string out;
      for (std::string_view c : choices) out += (out.empty() ? "" : ", ") + std::string(c);
      return out;
    }
    case SettingType::text: return std::string(valid_text);
    case SettingType::stages: return "hits integer >= 1, strictly increasing; threshold > 0";
  }
  return "";
}

std::string Setting::check(const SettingValue& v) const {
  switch (type) {
    case SettingType::integer: {
      const std::int64_t x = std::get<std::int64_t>(v);
      if (x < min_int || x > max_int)
        return (max_int == kMaxInt64 ? "must be at least " + std::to_string(min_int)
                                     : "must be in " + valid()) +
               ", got " + std::to_string(x);
      return "";
    }
    case SettingType::real: {
      const double x = std::get<double>(v);
      if (!std::isfinite(x)) return "must be a finite number, got " + number(x);
      const bool above = lo_open ? x > lo : x >= lo, below = hi_open ? x < hi : x <= hi;
      if (!above || !below) return "must be in " + valid() + ", got " + number(x);
      return "";
    }
    case SettingType::choice: {
      const std::string& x = std::get<std::string>(v);
      if (std::find(choices.begin(), choices.end(), x) == choices.end())
        return "unknown value '" + x + "'; expected one of: " + valid();
      return "";
    }
    case SettingType::text: {
      const std::string& x = std::get<std::string>(v);
      if (x.empty()) return "must not be empty";
      return check_text ? check_text(x) : "";
    }
    case SettingType::stages: {
      const auto& st = std::get<std::vector<Stage>>(v);
      for (std::size_t i = 0; i < st.size(); ++i) {
        if (st[i].hits < 1 || st[i].hits > std::uint64_t(kMaxInt64))
          return "stage " + std::to_string(i) + ": hits must be at least 1";
        if (!(st[i].threshold > 0) || !std::isfinite(st[i].threshold))
          return "stage " + std::to_string(i) + ": threshold must be positive";
        if (i > 0 && st[i].hits <= st[i - 1].hits) return "stage hits must increase strictly from stage to stage";
      }
      return "";
    }
    case SettingType::boolean: return "";
  }
  return "";
}

std::string Setting::format(const SettingValue& v) const {
  struct Visitor {
    std::string operator()(std::int64_t x) const { return std::to_string(x); }
    std::string operator()(double x) const { return number(x); }
    std::string operator()(bool x) const { return x ? "true" : "false"; }
    std::string operator()(const std::string& x) const { return "\"" + x + "\""; }
    std::string operator()(const std::vector<Stage>& st) const {
      std::string out = "[";
      for (const Stage& s : st)
        out += std::string(out.size() > 1 ? ", " : "") + "[" + std::to_string(s.hits) + ", " + number(s.threshold) + "]";
      return out + "]";
    }
  };
  return std::visit(Visitor{}, v);
}

std::string Setting::parse(const std::string& text, SettingValue& out) const {
  switch (type) {
    case SettingType::integer: {
      std::int64_t x = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), x);
      if (ec == std::errc() && end == text.data() + text.size()) {
        out = x;
        return check(out);
      }
      double d = 0;
      if (!whole_double(text, d) || !std::isfinite(d) || d != std::floor(d))
        return "expected an integer (such as 1000000 or 1e6), got '" + text + "'";
      // Integral but beyond what this setting takes (or beyond 64 bits): name the range, not the digits.
      if (d < double(min_int) || d > double(max_int)) return "must be in " + valid() + ", got " + text;
      out = static_cast<std::int64_t>(d);
      return check(out);
    }
    case SettingType::real: {
      double d = 0;
      if (!whole_double(text, d)) return "expected a number, got '" + text + "'";
      out = d;
      return check(out);
    }
    case SettingType::boolean:
      if (text == "true" || text == "false") {
        out = text == "true";
        return "";
      }
      return "expected true or false, got '" + text + "'";
    case SettingType::choice:
    case SettingType::text: out = text; return check(out);
    case SettingType::stages: return "is set in the scene file's [run] table only";
  }
  return "";
}

std::string check_setting_combination(const RunSettings& s, std::size_t patch_count) {
  const bool uniform = s.method == "uniform";
  if (!uniform && s.min_depth > s.max_depth)
    return "min_depth " + std::to_string(s.min_depth) + " exceeds max_depth " + std::to_string(s.max_depth) +
           "; lower min_depth or raise max_depth";
  // The whole uniform grid exists before the first photon (the adaptive start, which depends on each
  // patch's size, is checked where the forest is built).
  if (!uniform) return "";
  const double per_patch = (std::pow(4.0, s.grid_depth + 1) - 1) / 3;
  const double nodes = per_patch * double(patch_count);
  if (nodes > double(s.max_nodes)) {
    std::ostringstream why;
    why << "grid_depth " << s.grid_depth << " needs " << std::llround(nodes) << " nodes for " << patch_count
        << " patches, more than max_nodes " << s.max_nodes << "; lower grid_depth or raise max_nodes";
    return why.str();
  }
  return "";
}

std::string settings_markdown() {
  std::string out = "| key | flag | type | default | valid | meaning |\n|---|---|---|---|---|---|\n";
  const RunSettings defaults;
  for (const Setting& s : table()) {
    std::string flag = s.flag ? "`" + s.flag_name() + "`" : "(file only)";
    if (s.short_flag) flag += ", `-" + std::string(1, s.short_flag) + "`";
    out += "| `" + std::string(s.name) + "` | " + flag + " | " + s.type_name() + " | `" + s.format(s.get(defaults)) +
           "` | " + s.valid() + " | " + std::string(s.help) + " |\n";
  }
  return out;
}

}  // namespace hmcrad
