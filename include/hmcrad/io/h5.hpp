#pragma once
// A thin RAII layer over the HDF5 C API: files, groups, 1-D/2-D datasets of numbers, string datasets
// (variable-length UTF-8) and scalar attributes. Everything hmcrad stores goes through here; errors become std::runtime_error
// naming the file and the object.
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace hmcrad::h5 {

// Calls an HDF5 close function with HDF5's error printing off (hmcrad reports errors itself).
herr_t close_quietly(herr_t (*close)(hid_t), hid_t id);

// Owns one HDF5 identifier and closes it with the right function.
class Handle {
 public:
  Handle() = default;
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) { reset(); id_ = o.id_; close_ = o.close_; o.id_ = -1; }
    return *this;
  }
  hid_t id() const { return id_; }
  void reset() { close(); }
  // Closes now and reports HDF5's verdict (a file's close writes what is still buffered).
  herr_t close() {
    const herr_t r = id_ >= 0 && close_ ? close_quietly(close_, id_) : 0;
    id_ = -1;
    return r;
  }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

// A file or group: both hold datasets, attributes and subgroups.
class Group {
 public:
  Group(Handle h, std::string path, std::string file) : h_(std::move(h)), path_(std::move(path)), file_(std::move(file)) {}

  Group create_group(const std::string& name) const;
  Group open_group(const std::string& name) const;
  bool exists(const std::string& name) const;

  template <class T> void write(const std::string& name, const std::vector<T>& data, std::size_t columns = 1) const;
  template <class T> std::vector<T> read(const std::string& name, std::size_t* columns = nullptr) const;
  void write_string(const std::string& name, const std::string& text) const;  // variable-length UTF-8
  void write_strings(const std::string& name, const std::vector<std::string>& texts) const;
  std::string read_string(const std::string& name) const;

  void set_attr(const std::string& name, const std::string& value) const;
  void set_attr(const std::string& name, std::int64_t value) const;
  void set_attr(const std::string& name, double value) const;
  std::string attr_string(const std::string& name) const;
  std::int64_t attr_int(const std::string& name) const;
  double attr_double(const std::string& name) const;
  bool has_attr(const std::string& name) const;
  // The `units` attribute of one of this group's datasets ("W/m^2", "m", "1" for dimensionless).
  void set_units(const std::string& dataset, const std::string& units) const;

  hid_t id() const { return h_.id(); }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }
  [[noreturn]] void fail(const std::string& what) const;
  hsize_t file_size() const;  // bytes, of the file this group is in
  // Writes what HDF5 has buffered to disk / closes the file now; both throw when HDF5 could not.
  void flush() const;
  void close();

 private:
  Handle h_;
  std::string path_, file_;
};

// Truncates. `userblock` bytes (0, or a power of two >= 512) are left free at the start of the file,
// for the caller's own header; HDF5 ignores them.
Group create_file(const std::string& path, hsize_t userblock = 0);
Group open_file(const std::string& path);    // read-only; throws a clear error on a bad or truncated file

}  // namespace hmcrad::h5
