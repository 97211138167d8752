// libFuzzer target: the result/checkpoint reader on mutated HDF5 files. A byte changed at random in a
// file is refused by its checksum before HDF5 reads it (io/checksum.hpp; HDF5 1.10 itself is not safe
// on damaged files, see tests/fuzz/README.md), so the mutations here are made through HDF5: the input
// picks a seed file (HMCRAD_FUZZ_RUN_SEEDS, small results and checkpoints) and a list of edits of its
// datasets and attributes (bytes of values overwritten, strings replaced, objects deleted or resized).
// The edited file is read without the checksum; it must be read or refused with InputError.
#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "hmcrad/errors.hpp"
#include "hmcrad/io/results.hpp"

namespace {

std::vector<std::string> load_seeds() {
  std::vector<std::string> seeds;
  const char* dir = std::getenv("HMCRAD_FUZZ_RUN_SEEDS");
  if (!dir) std::abort();  // tests/fuzz/run.sh sets it
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(entry.path(), std::ios::binary);
    seeds.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  std::sort(seeds.begin(), seeds.end());
  if (seeds.empty()) std::abort();
  return seeds;
}

// Every dataset (by path) and every attribute (object path, name) of a file, in name order.
struct Objects {
  std::vector<std::string> datasets;
  std::vector<std::pair<std::string, std::string>> attributes;
};

herr_t collect_attribute(hid_t, const char* name, const H5A_info_t*, void* op) {
  auto* pair = static_cast<std::pair<Objects*, std::string>*>(op);
  pair->first->attributes.emplace_back(pair->second, name);
  return 0;
}

herr_t collect_object(hid_t root, const char* name, const H5O_info_t* info, void* op) {
  auto* objects = static_cast<Objects*>(op);
  if (info->type == H5O_TYPE_DATASET) objects->datasets.emplace_back(name);
  std::pair<Objects*, std::string> pair{objects, name};
  hsize_t index = 0;
  H5Aiterate_by_name(root, name, H5_INDEX_NAME, H5_ITER_INC, &index, collect_attribute, &pair, H5P_DEFAULT);
  return 0;
}

void write_string(hid_t object, hid_t type, const std::string& text, bool attribute) {
  hid_t mem = H5Tcopy(H5T_C_S1);
  H5Tset_size(mem, H5T_VARIABLE);
  const char* p = text.c_str();
  if (H5Tis_variable_str(type) > 0) {
    attribute ? H5Awrite(object, mem, &p) : H5Dwrite(object, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p);
  } else {
    std::string fixed = text;
    fixed.resize(H5Tget_size(type), '\0');
    attribute ? H5Awrite(object, type, fixed.data()) : H5Dwrite(object, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, fixed.data());
  }
  H5Tclose(mem);
}

// Overwrites some bytes of a numeric dataset's or attribute's values, or replaces a string.
void edit_values(FuzzedDataProvider& in, hid_t object, bool attribute) {
  const hid_t type = attribute ? H5Aget_type(object) : H5Dget_type(object);
  const hid_t space = attribute ? H5Aget_space(object) : H5Dget_space(object);
  const hssize_t points = H5Sget_simple_extent_npoints(space);
  if (H5Tget_class(type) == H5T_STRING) {
    if (points == 1) write_string(object, type, in.ConsumeRandomLengthString(4096), attribute);
  } else if (points > 0 && std::size_t(points) * H5Tget_size(type) <= (std::size_t(1) << 24)) {
    std::vector<std::uint8_t> bytes(std::size_t(points) * H5Tget_size(type));
    const herr_t r = attribute ? H5Aread(object, type, bytes.data())
                               : H5Dread(object, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
    if (r >= 0) {
      for (int n = in.ConsumeIntegralInRange(1, 8); n > 0 && in.remaining_bytes() > 0; --n)
        bytes[in.ConsumeIntegralInRange<std::size_t>(0, bytes.size() - 1)] = in.ConsumeIntegral<std::uint8_t>();
      attribute ? H5Awrite(object, type, bytes.data())
                : H5Dwrite(object, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
    }
  }
  H5Sclose(space);
  H5Tclose(type);
}

// Replaces a numeric dataset by one of another length (its first values kept, the rest fuzzed).
void resize_dataset(FuzzedDataProvider& in, hid_t file, const std::string& path) {
  const hid_t set = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  const hid_t type = H5Dget_type(set), space = H5Dget_space(set);
  const int rank = H5Sget_simple_extent_ndims(space);
  hsize_t dims[2] = {0, 1};
  if (H5Tget_class(type) != H5T_STRING && (rank == 1 || rank == 2) && H5Sget_simple_extent_dims(space, dims, nullptr) == rank) {
    const std::size_t element = H5Tget_size(type) * (rank == 2 ? dims[1] : 1);
    std::vector<std::uint8_t> bytes(dims[0] * element);
    H5Dread(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
    dims[0] = in.ConsumeIntegralInRange<hsize_t>(0, dims[0] + 4);
    bytes.resize(dims[0] * element, in.ConsumeIntegral<std::uint8_t>());
    H5Dclose(set);
    H5Ldelete(file, path.c_str(), H5P_DEFAULT);
    const hid_t new_space = H5Screate_simple(rank, dims, nullptr);
    const hid_t made = H5Dcreate2(file, path.c_str(), type, new_space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (made >= 0 && !bytes.empty()) H5Dwrite(made, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
    if (made >= 0) H5Dclose(made);
    H5Sclose(new_space);
  } else {
    H5Dclose(set);
  }
  H5Sclose(space);
  H5Tclose(type);
}

void edit(FuzzedDataProvider& in, const std::string& path) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file < 0) std::abort();  // the seeds are valid files
  Objects objects;
  H5Ovisit(file, H5_INDEX_NAME, H5_ITER_INC, collect_object, &objects);
  for (int n = in.ConsumeIntegralInRange(1, 6); n > 0 && in.remaining_bytes() > 0; --n) {
    const bool on_attribute = in.ConsumeBool() && !objects.attributes.empty();
    const int kind = in.ConsumeIntegralInRange(0, 3);
    if (on_attribute) {
      const auto& [object, name] = objects.attributes[in.ConsumeIntegralInRange<std::size_t>(0, objects.attributes.size() - 1)];
      if (kind == 3) {
        H5Adelete_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT);
      } else {
        const hid_t a = H5Aopen_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
        if (a >= 0) edit_values(in, a, true), H5Aclose(a);
      }
    } else if (!objects.datasets.empty()) {
      const std::string& set = objects.datasets[in.ConsumeIntegralInRange<std::size_t>(0, objects.datasets.size() - 1)];
      if (H5Lexists(file, set.c_str(), H5P_DEFAULT) <= 0) continue;
      if (kind == 3) {
        H5Ldelete(file, set.c_str(), H5P_DEFAULT);
      } else if (kind == 2) {
        resize_dataset(in, file, set);
      } else {
        const hid_t d = H5Dopen2(file, set.c_str(), H5P_DEFAULT);
        if (d >= 0) edit_values(in, d, false), H5Dclose(d);
      }
    }
  }
  H5Fclose(file);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::vector<std::string> seeds = load_seeds();
  static const std::string path = "/tmp/hmcrad-fuzz-run-" + std::to_string(getpid()) + ".h5";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // the edits may fail; only the reader's answer matters
  FuzzedDataProvider in(data, size);
  const std::string& seed = seeds[in.ConsumeIntegralInRange<std::size_t>(0, seeds.size() - 1)];
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(seed.data(), std::streamsize(seed.size()));
  edit(in, path);
  try {
    (void)hmcrad::read_run_file_unverified(path);
  } catch (const hmcrad::InputError&) {
  }
  std::filesystem::remove(path);
  return 0;
}
