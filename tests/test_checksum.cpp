// The checksum block of results and checkpoints (io/checksum.hpp): an intact file verifies; a byte
// changed anywhere (in the block, in HDF5's superblock, in the data, at the very end) or a file cut
// short is refused with the file named; a file without the block is refused.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <vector>

#include "hmcrad/errors.hpp"
#include "hmcrad/io/checksum.hpp"
#include "hmcrad/io/h5.hpp"
#include "hmcrad/io/results.hpp"

namespace hmcrad {
namespace {

class ChecksumTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("hmcrad-checksum-" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "sealed.h5").string();
    h5::Group f = h5::create_file(path_, kChecksumBlock);
    std::vector<double> values(5000);
    std::iota(values.begin(), values.end(), 0.5);
    f.write("values", values);
    f.set_attr("name", std::string("test"));
    f.close();
    write_checksum(path_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // A copy of the sealed file with the byte at `offset` changed.
  std::string flipped(std::uintmax_t offset) const {
    const std::string copy = (dir_ / ("flip-" + std::to_string(offset) + ".h5")).string();
    std::filesystem::copy_file(path_, copy);
    std::fstream f(copy, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(std::streamoff(offset));
    const char c = char(f.get());
    f.seekp(std::streamoff(offset));
    f.put(char(c ^ 0x01));
    return copy;
  }

  std::filesystem::path dir_;
  std::string path_;
};

TEST_F(ChecksumTest, AnIntactFileVerifiesAndHdf5StillReadsIt) {
  EXPECT_NO_THROW(verify_checksum(path_));
  const h5::Group f = h5::open_file(path_);
  EXPECT_EQ(f.read<double>("values").at(4999), 4999.5);
}

TEST_F(ChecksumTest, AByteChangedAnywhereIsRefusedNamingTheFile) {
  const std::uintmax_t size = std::filesystem::file_size(path_);
  ASSERT_GT(size, 40000u);
  // In the magic, in the digest, in the block's zeros, HDF5's signature, its superblock, the data, the end.
  for (std::uintmax_t offset : {std::uintmax_t(0), std::uintmax_t(20), std::uintmax_t(100), std::uintmax_t(511),
                                std::uintmax_t(512), std::uintmax_t(540), size / 3, size / 2, size - 1}) {
    const std::string copy = flipped(offset);
    try {
      verify_checksum(copy);
      ADD_FAILURE() << "a byte changed at " << offset << " of " << size << " was not detected";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(copy), std::string::npos) << e.what();
    }
  }
}

TEST_F(ChecksumTest, AFileCutShortOrWithoutTheBlockIsRefused) {
  const std::string cut = (dir_ / "cut.h5").string();
  std::filesystem::copy_file(path_, cut);
  std::filesystem::resize_file(cut, std::filesystem::file_size(cut) - 100);
  EXPECT_THROW(verify_checksum(cut), InputError);
  const std::string plain = (dir_ / "plain.h5").string();
  h5::Group f = h5::create_file(plain);
  f.write("values", std::vector<double>{1, 2, 3});
  f.close();
  EXPECT_THROW(verify_checksum(plain), InputError);
  EXPECT_THROW(verify_checksum((dir_ / "missing.h5").string()), InputError);
}

}  // namespace
}  // namespace hmcrad

namespace hmcrad {
namespace {

// Raw-byte mutations of results found by fuzzing before every read was checked (tests/fuzz/README.md):
// one whose damaged dataset shape claimed ~10^15 elements (the reader set the memory aside and ran for
// minutes), one on which HDF5 1.10 itself reads freed memory. Both lack the checksum block and are
// refused by it; the first is also refused by the shape check when read without the checksum.
const std::string kFound = std::string(HMCRAD_SOURCE_DIR) + "/tests/fuzz/regressions/hdf5-files/";

TEST(FuzzFound, DamagedFilesAreRefusedBeforeHdf5ReadsThem) {
  for (const char* name : {"huge-dataset-shape.h5", "libhdf5-use-after-free.h5"}) {
    try {
      verify_checksum(kFound + name);
      ADD_FAILURE() << name << " was not refused";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

TEST(FuzzFound, ADatasetLargerThanItsFileIsRefusedBeforeItsMemoryIsSetAside) {
  // The file is of format version 1, which the reader now refuses first: its forest is read directly.
  const h5::Group forest = h5::open_file(kFound + "huge-dataset-shape.h5").open_group("forest");
  int refused = 0;
  for (const char* name : {"depth", "role", "next_stage", "patch", "ix", "iy", "cell", "parent", "first_child"}) {
    try {
      (void)forest.read<std::uint8_t>(name);
    } catch (const std::runtime_error& e) {
      refused += std::string(e.what()).find("claims more elements than the file holds") != std::string::npos;
    }
  }
  EXPECT_EQ(refused, 1);
}

}  // namespace
}  // namespace hmcrad
