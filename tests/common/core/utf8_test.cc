#include "common/core/utf8.h"

#include <gtest/gtest.h>

namespace grace::core {
namespace {

TEST(Utf8Test, AcceptsWellFormedAndRefusesEverythingElse) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("scene-1"));
  EXPECT_TRUE(IsValidUtf8("Sz\xC3\xA9ne \xE2\x82\xAC \xF0\x9F\xA4\x96"));  // é € robot emoji
  EXPECT_FALSE(IsValidUtf8("\xFF"));
  EXPECT_FALSE(IsValidUtf8("a\xC3"));              // truncated
  EXPECT_FALSE(IsValidUtf8("\xC0\xAF"));           // overlong '/'
  EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));       // surrogate
  EXPECT_FALSE(IsValidUtf8("\xF4\x90\x80\x80"));   // above U+10FFFF
}

TEST(Utf8Test, EscapesOnlyTheBadBytes) {
  EXPECT_EQ(EscapeInvalidUtf8("ok \xC3\xA9"), "ok \xC3\xA9");
  EXPECT_EQ(EscapeInvalidUtf8("s\xFF\xFE-1"), "s\\xFF\\xFE-1");
  EXPECT_TRUE(IsValidUtf8(EscapeInvalidUtf8("a\xC3")));
}

}  // namespace
}  // namespace grace::core
