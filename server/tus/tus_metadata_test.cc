#include <gtest/gtest.h>

#include "server/tus/tus_service.h"

namespace rfs::server::tus {
namespace {

TEST(UploadMetadataTest, ParsesPairsAndRefusesMalformedHeaders) {
  auto m = ParseUploadMetadata(
      "filename c3VydmV5LnRhcg==, sha256 YWJj,is_confidential");
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->at("filename"), "survey.tar");
  EXPECT_EQ(m->at("sha256"), "abc");
  EXPECT_EQ(m->at("is_confidential"), "");
  EXPECT_TRUE(ParseUploadMetadata("")->empty());
  EXPECT_FALSE(ParseUploadMetadata("filename !!"));    // Not base64.
  EXPECT_FALSE(ParseUploadMetadata("a YQ==,a YQ=="));  // Repeated key.
  EXPECT_FALSE(ParseUploadMetadata("a YQ==,"));        // Empty pair.
  EXPECT_FALSE(ParseUploadMetadata("a YQ== YQ=="));    // Two values.
  EXPECT_FALSE(ParseUploadMetadata(" ,a"));            // No key.
}

}  // namespace
}  // namespace rfs::server::tus
