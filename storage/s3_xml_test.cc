#include "storage/internal/s3_xml.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rfs::storage::internal {
namespace {

using ::testing::HasSubstr;

// What Swift's s3api answered to a listing on this machine, trimmed.
constexpr char kListPage[] =
    "<?xml version='1.0' encoding='UTF-8'?>\n"
    "<ListBucketResult xmlns=\"http://s3.amazonaws.com/doc/2006-03-01/\">"
    "<Name>bkt</Name><Prefix>a/</Prefix><KeyCount>2</KeyCount>"
    "<MaxKeys>2</MaxKeys><IsTruncated>true</IsTruncated>"
    "<NextContinuationToken>YS9iL2tleTI=</NextContinuationToken>"
    "<Contents><Key>a/b/key1</Key>"
    "<LastModified>2026-12-24T12:36:13.250Z</LastModified>"
    "<ETag>\"b1946ac92492d2347c6235b4d2611184\"</ETag><Size>6</Size>"
    "<StorageClass>STANDARD</StorageClass></Contents>"
    "<Contents><Key>a/b/key&amp;2</Key>"
    "<LastModified>1970-01-01T00:00:01Z</LastModified>"
    "<Size>12884901888</Size></Contents></ListBucketResult>";

TEST(S3XmlTest, ListPageGivesObjectsAndTheContinuationToken) {
  auto page = ParseListObjectsV2(kListPage);
  ASSERT_TRUE(page.ok()) << page.status();
  EXPECT_TRUE(page->is_truncated);
  EXPECT_EQ(page->next_continuation_token, "YS9iL2tleTI=");
  ASSERT_EQ(page->objects.size(), 2u);
  EXPECT_EQ(page->objects[0].key, "a/b/key1");
  EXPECT_EQ(page->objects[0].size_bytes, 6u);
  // 2026-12-24T12:36:13Z is 1798115773 s after the epoch.
  EXPECT_EQ(page->objects[0].last_modified.ns(), 1798115773'250'000'000);
  EXPECT_EQ(page->objects[1].key, "a/b/key&2");
  EXPECT_EQ(page->objects[1].size_bytes, 12884901888u);
  EXPECT_EQ(page->objects[1].last_modified.ns(), 1'000'000'000);
}

TEST(S3XmlTest, BadListingsAreRefusedWithTheReason) {
  EXPECT_THAT(
      ParseListObjectsV2("<ListBucketResult><Contents>").status().message(),
      HasSubstr("malformed XML"));
  EXPECT_THAT(
      ParseListObjectsV2("<Error><Code>X</Code></Error>").status().message(),
      HasSubstr("<Error>, expected <ListBucketResult>"));
  EXPECT_THAT(ParseListObjectsV2("<ListBucketResult><Contents><Size>-1"
                                 "</Size></Contents></ListBucketResult>")
                  .status()
                  .message(),
              HasSubstr("bad <Size> '-1'"));
  EXPECT_THAT(ParseListObjectsV2("<ListBucketResult><IsTruncated>true</"
                                 "IsTruncated></ListBucketResult>")
                  .status()
                  .message(),
              HasSubstr("without a NextContinuationToken"));
}

TEST(S3XmlTest, ErrorBodiesGiveCodeAndMessage) {
  const S3ErrorBody error = ParseS3ErrorBody(
      "<?xml version='1.0' encoding='UTF-8'?>\n<Error><Code>"
      "SignatureDoesNotMatch</Code><Message>The request signature we "
      "calculated does not match</Message><RequestId>tx1</RequestId></Error>");
  EXPECT_EQ(error.code, "SignatureDoesNotMatch");
  EXPECT_EQ(error.message,
            "The request signature we calculated does not match");
  EXPECT_EQ(ParseS3ErrorBody("").code, "");
  EXPECT_EQ(ParseS3ErrorBody("<html><body>502 Bad Gateway</body></html>").code,
            "");
}

TEST(S3XmlTest, MultipartAnswers) {
  auto id = ParseInitiateMultipartUpload(
      "<InitiateMultipartUploadResult><Bucket>b</Bucket><Key>k</Key>"
      "<UploadId>MzRjZ</UploadId></InitiateMultipartUploadResult>");
  ASSERT_TRUE(id.ok()) << id.status();
  EXPECT_EQ(*id, "MzRjZ");
  EXPECT_FALSE(ParseInitiateMultipartUpload("<InitiateMultipartUploadResult></"
                                            "InitiateMultipartUploadResult>")
                   .ok());

  auto done = ParseCompleteMultipartUpload(
      "<CompleteMultipartUploadResult><ETag>\"x-2\"</ETag>"
      "</CompleteMultipartUploadResult>");
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_FALSE(done->has_value());
  auto failed = ParseCompleteMultipartUpload(
      "<Error><Code>InternalError</Code><Message>try again</Message></Error>");
  ASSERT_TRUE(failed.ok()) << failed.status();
  ASSERT_TRUE(failed->has_value());
  EXPECT_EQ((*failed)->code, "InternalError");
}

TEST(S3XmlTest, Iso8601TimesInUtcOnly) {
  EXPECT_EQ(ParseIso8601Utc("2000-03-01T00:00:00Z")->ns(),
            951868800'000'000'000);
  EXPECT_EQ(ParseIso8601Utc("2000-03-01T00:00:00.5Z")->ns(),
            951868800'500'000'000);
  EXPECT_FALSE(ParseIso8601Utc("2000-03-01T00:00:00+01:00").ok());
  EXPECT_FALSE(ParseIso8601Utc("yesterday").ok());
}

TEST(S3XmlTest, EscapesElementText) {
  EXPECT_EQ(XmlEscape("\"a\"&<b>'"), "&quot;a&quot;&amp;&lt;b&gt;&apos;");
}

}  // namespace
}  // namespace rfs::storage::internal
