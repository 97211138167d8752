#include "hmcrad/io/h5.hpp"

#include <optional>
#include <stdexcept>
#include <type_traits>

namespace hmcrad::h5 {
namespace {

// HDF5 prints its own error stack by default; hmcrad reports one clear line instead.
struct SilenceErrors {
  SilenceErrors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};
const SilenceErrors silence;

template <class T> hid_t native_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  else if constexpr (std::is_same_v<T, float>) return H5T_NATIVE_FLOAT;
  else if constexpr (std::is_same_v<T, std::int32_t>) return H5T_NATIVE_INT32;
  else if constexpr (std::is_same_v<T, std::uint32_t>) return H5T_NATIVE_UINT32;
  else if constexpr (std::is_same_v<T, std::int64_t>) return H5T_NATIVE_INT64;
  else if constexpr (std::is_same_v<T, std::uint64_t>) return H5T_NATIVE_UINT64;
  else if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_NATIVE_UINT8;
  else static_assert(sizeof(T) == 0, "unsupported HDF5 element type");
}

// Strings are written variable-length UTF-8 (h5py reads them as str); fixed-length strings of format
// version 1 files are still read, so that such a file is refused with its version, not an HDF5 error.
Handle string_type() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.id(), H5T_VARIABLE);
  H5Tset_cset(t.id(), H5T_CSET_UTF8);
  return t;
}

// Reads a scalar string of either kind through `read(memory_type, buffer)`; nothing if the read fails.
template <class Read> std::optional<std::string> read_any_string(hid_t stored_type, Read read) {
  if (H5Tis_variable_str(stored_type) > 0) {
    Handle mem = string_type();
    char* p = nullptr;
    if (read(mem.id(), &p) < 0) return std::nullopt;
    std::string out = p ? p : "";
    H5free_memory(p);
    return out;
  }
  const std::size_t size = H5Tget_size(stored_type);
  std::string out(size, '\0');
  if (read(stored_type, out.data()) < 0) return std::nullopt;
  out.resize(out.find('\0') == std::string::npos ? size : out.find('\0'));
  return out;
}

}  // namespace

void Group::fail(const std::string& what) const {
  throw std::runtime_error(file_ + ": " + what + (path_.empty() || path_ == "/" ? "" : " (in " + path_ + ")"));
}

void Group::close() {
  if (h_.close() < 0) fail("cannot finish writing the file (is the disk full?)");
}

Group Group::create_group(const std::string& name) const {
  Handle g(H5Gcreate2(id(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (g.id() < 0) fail("cannot create group '" + name + "'");
  return Group(std::move(g), path_ + "/" + name, file_);
}

Group Group::open_group(const std::string& name) const {
  if (!exists(name)) fail("missing group '" + name + "'");
  Handle g(H5Gopen2(id(), name.c_str(), H5P_DEFAULT), H5Gclose);
  if (g.id() < 0) fail("cannot open group '" + name + "'");
  return Group(std::move(g), path_ + "/" + name, file_);
}

bool Group::exists(const std::string& name) const { return H5Lexists(id(), name.c_str(), H5P_DEFAULT) > 0; }

template <class T>
void Group::write(const std::string& name, const std::vector<T>& data, std::size_t columns) const {
  const hsize_t dims[2] = {columns ? data.size() / columns : 0, columns};
  Handle space(H5Screate_simple(columns > 1 ? 2 : 1, dims, nullptr), H5Sclose);
  Handle set(H5Dcreate2(id(), name.c_str(), native_type<T>(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
             H5Dclose);
  if (set.id() < 0) fail("cannot create dataset '" + name + "'");
  if (!data.empty() && H5Dwrite(set.id(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0)
    fail("cannot write dataset '" + name + "'");
}

template <class T>
std::vector<T> Group::read(const std::string& name, std::size_t* columns) const {
  if (!exists(name)) fail("missing dataset '" + name + "'");
  Handle set(H5Dopen2(id(), name.c_str(), H5P_DEFAULT), H5Dclose);
  if (set.id() < 0) fail("cannot open dataset '" + name + "'");
  Handle space(H5Dget_space(set.id()), H5Sclose);
  hsize_t dims[2] = {0, 1};
  const int rank = H5Sget_simple_extent_dims(space.id(), dims, nullptr);
  if (rank < 1 || rank > 2) fail("dataset '" + name + "' has an unexpected shape");
  if (columns) *columns = rank == 2 ? dims[1] : 1;
  std::vector<T> out(dims[0] * (rank == 2 ? dims[1] : 1));
  if (!out.empty() && H5Dread(set.id(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    fail("cannot read dataset '" + name + "' (file truncated or corrupt?)");
  return out;
}

void Group::write_string(const std::string& name, const std::string& text) const {
  Handle type = string_type();
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle set(H5Dcreate2(id(), name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  const char* p = text.c_str();
  if (set.id() < 0 || H5Dwrite(set.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p) < 0)
    fail("cannot write string '" + name + "'");
}

void Group::write_strings(const std::string& name, const std::vector<std::string>& texts) const {
  Handle type = string_type();
  const hsize_t dims[1] = {texts.size()};
  Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
  Handle set(H5Dcreate2(id(), name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  std::vector<const char*> p;
  for (const std::string& t : texts) p.push_back(t.c_str());
  if (set.id() < 0 || (!p.empty() && H5Dwrite(set.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data()) < 0))
    fail("cannot write strings '" + name + "'");
}

std::string Group::read_string(const std::string& name) const {
  if (!exists(name)) fail("missing dataset '" + name + "'");
  Handle set(H5Dopen2(id(), name.c_str(), H5P_DEFAULT), H5Dclose);
  if (set.id() < 0) fail("cannot open string '" + name + "'");
  Handle type(H5Dget_type(set.id()), H5Tclose);
  if (H5Tget_class(type.id()) != H5T_STRING) fail("dataset '" + name + "' is not a string");
  const auto out = read_any_string(type.id(), [&](hid_t mem, void* buf) {
    return H5Dread(set.id(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
  });
  if (!out) fail("cannot read string '" + name + "'");
  return *out;
}

namespace {
void write_attr(const Group& g, const std::string& name, hid_t type, const void* value) {
  if (H5Aexists(g.id(), name.c_str()) > 0) H5Adelete(g.id(), name.c_str());
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle a(H5Acreate2(g.id(), name.c_str(), type, space.id(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (a.id() < 0 || H5Awrite(a.id(), type, value) < 0) g.fail("cannot write attribute '" + name + "'");
}
Handle open_attr(const Group& g, const std::string& name) {
  if (H5Aexists(g.id(), name.c_str()) <= 0) g.fail("missing attribute '" + name + "'");
  Handle a(H5Aopen(g.id(), name.c_str(), H5P_DEFAULT), H5Aclose);
  if (a.id() < 0) g.fail("cannot open attribute '" + name + "'");
  return a;
}
}  // namespace

void Group::set_attr(const std::string& name, const std::string& value) const {
  Handle type = string_type();
  const char* p = value.c_str();
  write_attr(*this, name, type.id(), &p);
}

void Group::set_units(const std::string& dataset, const std::string& units) const {
  Handle set(H5Dopen2(id(), dataset.c_str(), H5P_DEFAULT), H5Dclose);
  if (set.id() < 0) fail("cannot open dataset '" + dataset + "'");
  Handle type = string_type();
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle a(H5Acreate2(set.id(), "units", type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  const char* p = units.c_str();
  if (a.id() < 0 || H5Awrite(a.id(), type.id(), &p) < 0) fail("cannot write the units of '" + dataset + "'");
}
void Group::set_attr(const std::string& name, std::int64_t value) const {
  write_attr(*this, name, H5T_NATIVE_INT64, &value);
}
void Group::set_attr(const std::string& name, double value) const { write_attr(*this, name, H5T_NATIVE_DOUBLE, &value); }

bool Group::has_attr(const std::string& name) const { return H5Aexists(id(), name.c_str()) > 0; }

std::string Group::attr_string(const std::string& name) const {
  Handle a = open_attr(*this, name);
  Handle type(H5Aget_type(a.id()), H5Tclose);
  if (H5Tget_class(type.id()) != H5T_STRING) fail("attribute '" + name + "' is not a string");
  const auto out = read_any_string(type.id(), [&](hid_t mem, void* buf) { return H5Aread(a.id(), mem, buf); });
  if (!out) fail("cannot read attribute '" + name + "'");
  return *out;
}
std::int64_t Group::attr_int(const std::string& name) const {
  Handle a = open_attr(*this, name);
  std::int64_t v = 0;
  if (H5Aread(a.id(), H5T_NATIVE_INT64, &v) < 0) fail("cannot read attribute '" + name + "'");
  return v;
}
double Group::attr_double(const std::string& name) const {
  Handle a = open_attr(*this, name);
  double v = 0;
  if (H5Aread(a.id(), H5T_NATIVE_DOUBLE, &v) < 0) fail("cannot read attribute '" + name + "'");
  return v;
}

Group create_file(const std::string& path) {
  Handle f(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (f.id() < 0) throw std::runtime_error(path + ": cannot create file (is the folder writable?)");
  return Group(std::move(f), "", path);
}

Group open_file(const std::string& path) {
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw std::runtime_error(path + ": not a readable HDF5 file (missing, truncated or corrupt)");
  Handle f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (f.id() < 0) throw std::runtime_error(path + ": cannot open HDF5 file (truncated or corrupt?)");
  return Group(std::move(f), "", path);
}

#define HMCRAD_H5_INSTANTIATE(T)                                                                   \
  template void Group::write<T>(const std::string&, const std::vector<T>&, std::size_t) const; \
  template std::vector<T> Group::read<T>(const std::string&, std::size_t*) const;
HMCRAD_H5_INSTANTIATE(double)
HMCRAD_H5_INSTANTIATE(float)
HMCRAD_H5_INSTANTIATE(std::int32_t)
HMCRAD_H5_INSTANTIATE(std::uint32_t)
HMCRAD_H5_INSTANTIATE(std::int64_t)
HMCRAD_H5_INSTANTIATE(std::uint64_t)
HMCRAD_H5_INSTANTIATE(std::uint8_t)
#undef HMCRAD_H5_INSTANTIATE

}  // namespace hmcrad::h5
