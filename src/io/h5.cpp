#include "hmcrad/io/h5.hpp"

#include <algorithm>
#include <optional>
#include <stdexcept>
#include <type_traits>

namespace hmcrad::h5 {
namespace {

// HDF5 prints its own error stack by default; hmcrad reports one clear line instead, with HDF5's own
// words for the innermost error (errors.hpp). Printing is off only while hmcrad calls into HDF5, so
// anything else in the process that uses HDF5 keeps its error reporting.
class Quiet {
 public:
  Quiet() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~Quiet() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  Quiet(const Quiet&) = delete;
  Quiet& operator=(const Quiet&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// The innermost entry of HDF5's error stack (where the failure was detected, e.g. a write's errno
// text), or "" when the last call succeeded.
herr_t take_innermost(unsigned n, const H5E_error2_t* e, void* out) {
  if (n == 0 && e->desc) *static_cast<std::string*>(out) = e->desc;
  return 0;
}
// A failed system call's description ("file write failed: time = ..., errno = 28, error message = 'No
// space left on device', buf = ...") is cut to its head and the system's words.
std::string hdf5_message() {
  std::string message;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, take_innermost, &message);
  for (char& c : message)
    if (c == '\n') c = ' ';
  const std::string key = "error message = '";
  const std::size_t at = message.find(key), colon = message.find(':');
  if (at == std::string::npos || colon == std::string::npos || colon > at) return message;
  const std::size_t from = at + key.size(), to = message.find('\'', from);
  return message.substr(0, colon) + ": " + message.substr(from, to == std::string::npos ? to : to - from);
}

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

// A transfer list whose conversion buffer fits `elements` variable-length strings. HDF5 1.10
// allocates and zeroes its whole default conversion buffer (1 MiB) for every write that converts, as
// variable-length strings do; for the results file's few short strings that zeroing was a seventh of
// a 1-photon run.
Handle string_transfer(hsize_t elements) {
  Handle x(H5Pcreate(H5P_DATASET_XFER), H5Pclose);
  const hsize_t bytes = std::max<hsize_t>(1024, elements * sizeof(hvl_t));
  H5Pset_buffer(x.id(), bytes, nullptr, nullptr);
  return x;
}

// Whether a dataset's or attribute's space holds one element: the scalar reads below read into room
// for one, and a damaged file may claim more.
bool one_element(hid_t space_id) {
  Handle space(space_id, H5Sclose);
  return space.id() >= 0 && H5Sget_simple_extent_npoints(space.id()) == 1;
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
  const std::string hdf5 = hdf5_message();
  throw std::runtime_error(file_ + ": " + what + (path_.empty() || path_ == "/" ? "" : " (in " + path_ + ")") +
                           (hdf5.empty() ? "" : " (HDF5: " + hdf5 + ")"));
}

hsize_t Group::file_size() const {
  const Quiet quiet;
  Handle file(H5Iget_file_id(id()), H5Fclose);
  hsize_t size = 0;
  if (file.id() < 0 || H5Fget_filesize(file.id(), &size) < 0) fail("cannot tell the file's size");
  return size;
}

herr_t close_quietly(herr_t (*close)(hid_t), hid_t id) {
  const Quiet quiet;
  return close(id);
}

void Group::flush() const {
  const Quiet quiet;
  if (H5Fflush(id(), H5F_SCOPE_GLOBAL) < 0) fail("cannot flush the file to disk (is the disk full?)");
}

void Group::close() {
  const Quiet quiet;
  if (h_.close() < 0) fail("cannot finish writing the file (is the disk full?)");
}

Group Group::create_group(const std::string& name) const {
  const Quiet quiet;
  Handle g(H5Gcreate2(id(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (g.id() < 0) fail("cannot create group '" + name + "'");
  return Group(std::move(g), path_ + "/" + name, file_);
}

Group Group::open_group(const std::string& name) const {
  const Quiet quiet;
  if (!exists(name)) fail("missing group '" + name + "'");
  Handle g(H5Gopen2(id(), name.c_str(), H5P_DEFAULT), H5Gclose);
  if (g.id() < 0) fail("cannot open group '" + name + "'");
  return Group(std::move(g), path_ + "/" + name, file_);
}

bool Group::exists(const std::string& name) const {
  const Quiet quiet;
  return H5Lexists(id(), name.c_str(), H5P_DEFAULT) > 0;
}

template <class T>
void Group::write(const std::string& name, const std::vector<T>& data, std::size_t columns) const {
  const Quiet quiet;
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
  const Quiet quiet;
  if (!exists(name)) fail("missing dataset '" + name + "'");
  Handle set(H5Dopen2(id(), name.c_str(), H5P_DEFAULT), H5Dclose);
  if (set.id() < 0) fail("cannot open dataset '" + name + "'");
  Handle space(H5Dget_space(set.id()), H5Sclose);
  // The rank first: the dimensions are written into a 2-element array.
  const int rank = H5Sget_simple_extent_ndims(space.id());
  if (rank < 1 || rank > 2) fail("dataset '" + name + "' has an unexpected shape");
  hsize_t dims[2] = {0, 1};
  if (H5Sget_simple_extent_dims(space.id(), dims, nullptr) != rank) fail("cannot read the shape of dataset '" + name + "'");
  // hmcrad stores datasets uncompressed, so none is larger than the file: a damaged shape claiming more
  // is refused here, before memory is set aside for it.
  const hsize_t limit = file_size() / sizeof(T);
  if (dims[0] > limit || (rank == 2 && dims[1] > 0 && dims[0] * dims[1] / dims[1] != dims[0]) ||
      dims[0] * (rank == 2 ? dims[1] : 1) > limit)
    fail("dataset '" + name + "' claims more elements than the file holds (damaged file?)");
  if (columns) *columns = rank == 2 ? dims[1] : 1;
  std::vector<T> out(dims[0] * (rank == 2 ? dims[1] : 1));
  if (!out.empty() && H5Dread(set.id(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    fail("cannot read dataset '" + name + "' (file truncated or corrupt?)");
  return out;
}

void Group::write_string(const std::string& name, const std::string& text) const {
  const Quiet quiet;
  Handle type = string_type();
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle set(H5Dcreate2(id(), name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  const char* p = text.c_str();
  if (set.id() < 0 || H5Dwrite(set.id(), type.id(), H5S_ALL, H5S_ALL, string_transfer(1).id(), &p) < 0)
    fail("cannot write string '" + name + "'");
}

void Group::write_strings(const std::string& name, const std::vector<std::string>& texts) const {
  const Quiet quiet;
  Handle type = string_type();
  const hsize_t dims[1] = {texts.size()};
  Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
  Handle set(H5Dcreate2(id(), name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  std::vector<const char*> p;
  for (const std::string& t : texts) p.push_back(t.c_str());
  const Handle transfer = string_transfer(p.size());
  if (set.id() < 0 || (!p.empty() && H5Dwrite(set.id(), type.id(), H5S_ALL, H5S_ALL, transfer.id(), p.data()) < 0))
    fail("cannot write strings '" + name + "'");
}

std::string Group::read_string(const std::string& name) const {
  const Quiet quiet;
  if (!exists(name)) fail("missing dataset '" + name + "'");
  Handle set(H5Dopen2(id(), name.c_str(), H5P_DEFAULT), H5Dclose);
  if (set.id() < 0) fail("cannot open string '" + name + "'");
  Handle type(H5Dget_type(set.id()), H5Tclose);
  if (H5Tget_class(type.id()) != H5T_STRING) fail("dataset '" + name + "' is not a string");
  if (!one_element(H5Dget_space(set.id()))) fail("dataset '" + name + "' is not a single string");
  const auto out = read_any_string(type.id(), [&](hid_t mem, void* buf) {
    return H5Dread(set.id(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
  });
  if (!out) fail("cannot read string '" + name + "'");
  return *out;
}

namespace {
void write_attr(const Group& g, const std::string& name, hid_t type, const void* value) {
  const Quiet quiet;
  if (H5Aexists(g.id(), name.c_str()) > 0) H5Adelete(g.id(), name.c_str());
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle a(H5Acreate2(g.id(), name.c_str(), type, space.id(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (a.id() < 0 || H5Awrite(a.id(), type, value) < 0) g.fail("cannot write attribute '" + name + "'");
}
Handle open_attr(const Group& g, const std::string& name) {
  const Quiet quiet;
  if (H5Aexists(g.id(), name.c_str()) <= 0) g.fail("missing attribute '" + name + "'");
  Handle a(H5Aopen(g.id(), name.c_str(), H5P_DEFAULT), H5Aclose);
  if (a.id() < 0) g.fail("cannot open attribute '" + name + "'");
  if (!one_element(H5Aget_space(a.id()))) g.fail("attribute '" + name + "' is not a single value");
  return a;
}
}  // namespace

void Group::set_attr(const std::string& name, const std::string& value) const {
  const Quiet quiet;
  Handle type = string_type();
  const char* p = value.c_str();
  write_attr(*this, name, type.id(), &p);
}

void Group::set_units(const std::string& dataset, const std::string& units) const {
  const Quiet quiet;
  Handle set(H5Dopen2(id(), dataset.c_str(), H5P_DEFAULT), H5Dclose);
  if (set.id() < 0) fail("cannot open dataset '" + dataset + "'");
  Handle type = string_type();
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle a(H5Acreate2(set.id(), "units", type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  const char* p = units.c_str();
  if (a.id() < 0 || H5Awrite(a.id(), type.id(), &p) < 0) fail("cannot write the units of '" + dataset + "'");
}
void Group::set_attr(const std::string& name, std::int64_t value) const {
  const Quiet quiet;
  write_attr(*this, name, H5T_NATIVE_INT64, &value);
}
void Group::set_attr(const std::string& name, double value) const {
  const Quiet quiet;
  write_attr(*this, name, H5T_NATIVE_DOUBLE, &value);
}

bool Group::has_attr(const std::string& name) const {
  const Quiet quiet;
  return H5Aexists(id(), name.c_str()) > 0;
}

std::string Group::attr_string(const std::string& name) const {
  const Quiet quiet;
  Handle a = open_attr(*this, name);
  Handle type(H5Aget_type(a.id()), H5Tclose);
  if (H5Tget_class(type.id()) != H5T_STRING) fail("attribute '" + name + "' is not a string");
  const auto out = read_any_string(type.id(), [&](hid_t mem, void* buf) { return H5Aread(a.id(), mem, buf); });
  if (!out) fail("cannot read attribute '" + name + "'");
  return *out;
}
std::int64_t Group::attr_int(const std::string& name) const {
  const Quiet quiet;
  Handle a = open_attr(*this, name);
  std::int64_t v = 0;
  if (H5Aread(a.id(), H5T_NATIVE_INT64, &v) < 0) fail("cannot read attribute '" + name + "'");
  return v;
}
double Group::attr_double(const std::string& name) const {
  const Quiet quiet;
  Handle a = open_attr(*this, name);
  double v = 0;
  if (H5Aread(a.id(), H5T_NATIVE_DOUBLE, &v) < 0) fail("cannot read attribute '" + name + "'");
  return v;
}

Group create_file(const std::string& path, hsize_t userblock) {
  const Quiet quiet;
  Handle plist(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  if (plist.id() < 0 || (userblock > 0 && H5Pset_userblock(plist.id(), userblock) < 0))
    throw std::runtime_error(path + ": cannot set up the file's header block");
  Handle f(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, plist.id(), H5P_DEFAULT), H5Fclose);
  if (f.id() < 0) {
    const std::string hdf5 = hdf5_message();
    throw std::runtime_error(path + ": cannot create file" +
                             (hdf5.empty() ? " (is the folder writable?)" : " (HDF5: " + hdf5 + ")"));
  }
  return Group(std::move(f), "", path);
}

Group open_file(const std::string& path) {
  const Quiet quiet;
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
