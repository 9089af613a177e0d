#ifndef RFS_STORAGE_TESTING_FRAME_STORE_CONTRACT_H_
#define RFS_STORAGE_TESTING_FRAME_STORE_CONTRACT_H_

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>

#include "core/testing/test_env.h"
#include "storage/database.h"
#include "storage/frame_store.h"
#include "storage/sha256.h"

namespace rfs::storage::testing {

// The FrameStore contract, one parameterised suite (FrameStoreTest, its tests
// in frame_store_contract.cc) that every implementation passes: each test
// executable that links the .cc instantiates it with its stores, e.g.
//   INSTANTIATE_TEST_SUITE_P(Stores, FrameStoreTest,
//                            ::testing::Values(NamedStoreFactory{...}),
//                            StoreFactoryName);

// A store over a fresh directory (and whatever else it needs kept alive).
struct StoreUnderTest {
  rfs::testing::TempDir dir;
  std::optional<Database> db;
  std::unique_ptr<FrameStore> store;
};

// Fills in `store`; reports a failure with gtest's ASSERT_* when it cannot.
using StoreFactory = std::function<void(StoreUnderTest&)>;

struct NamedStoreFactory {
  std::string name;
  StoreFactory make;
  friend void PrintTo(const NamedStoreFactory& f, std::ostream* os) {
    *os << f.name;
  }
};

// Writes `bytes` to a new file at `path`.
void WriteTestFile(const std::filesystem::path& path, std::string_view bytes);

inline std::string StoreFactoryName(
    const ::testing::TestParamInfo<NamedStoreFactory>& info) {
  return info.param.name;
}

class FrameStoreTest : public ::testing::TestWithParam<NamedStoreFactory> {
 protected:
  void SetUp() override { GetParam().make(s_); }
  FrameStore& store() { return *s_.store; }
  // A path for a file in a scratch folder outside the store.
  std::filesystem::path scratch(const std::string& name);

  StoreUnderTest s_;
  const std::string bytes_ =
      std::string("\x89PNG\r\n\x1a\n\0\x01", 10) + std::string(5000, 'q');
  const std::string key_ = Sha256Hex(bytes_);
};

}  // namespace rfs::storage::testing

#endif  // RFS_STORAGE_TESTING_FRAME_STORE_CONTRACT_H_
