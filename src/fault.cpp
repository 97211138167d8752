#include "hmcrad/fault.hpp"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

namespace hmcrad {

void fault_point(const char* point) {
  static const char* spec = std::getenv("HMCRAD_FAULT_HOLD");
  if (!spec) return;
  const std::string s(spec), prefix = std::string(point) + ":";
  if (s.rfind(prefix, 0) != 0) return;
  const std::size_t colon = s.find(':', prefix.size());
  if (colon == std::string::npos) return;
  static int reached = 0;
  if (++reached != std::atoi(s.substr(prefix.size(), colon - prefix.size()).c_str())) return;
  const std::string file = s.substr(colon + 1);
  std::ofstream(file) << point << "\n";
  std::error_code ec;
  // Polling is fine here: this only runs under a fault test, which removes the file to release it.
  for (int i = 0; i < 600 && std::filesystem::exists(file, ec); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
}

}  // namespace hmcrad
