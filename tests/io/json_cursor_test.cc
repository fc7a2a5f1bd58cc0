#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "rdesign/io/json_cursor.h"

namespace rdesign::io {
namespace {

using nlohmann::json;

TEST(JsonCursor, NamesThePathOfANonPositiveNumber) {
  const json doc = json::parse(R"({"plant": {"legs": [{"R": 1.0}, {"R": -2.5}]}})");
  const JsonCursor root = JsonCursor::Root(doc);
  const JsonCursor legs = root.Member("plant").Member("legs");
  ASSERT_EQ(legs.ExpectArraySize(2, 2), 2u);
  EXPECT_EQ(legs.Element(0).Member("R").AsNumber(NumberRule::Positive()), 1.0);
  legs.Element(1).Member("R").AsNumber(NumberRule::Positive());
  ASSERT_FALSE(root.ok());
  EXPECT_EQ(root.status().field_path(), "$.plant.legs[1].R");
  EXPECT_EQ(root.status().message(), "must be > 0 (got -2.5)");
}

TEST(JsonCursor, KeepsOnlyTheFirstError) {
  const json doc = json::parse(R"({"a": "x", "b": -1})");
  const JsonCursor root = JsonCursor::Root(doc);
  root.Member("a").AsNumber();
  root.Member("b").AsNumber(NumberRule::Positive());
  EXPECT_EQ(root.status().field_path(), "$.a");
  EXPECT_EQ(root.status().message(), "expected a number, got string");
}

TEST(JsonCursor, ReportsMissingAndUnknownKeys) {
  const json doc = json::parse(R"({"kp": 1, "typo": 2})");
  {
    const JsonCursor root = JsonCursor::Root(doc);
    root.Member("count").AsInteger(1, 10);
    EXPECT_EQ(root.status().field_path(), "$.count");
    EXPECT_EQ(root.status().message(), "missing required key \"count\"");
  }
  {
    const JsonCursor root = JsonCursor::Root(doc);
    root.ExpectOnlyKeys({"kp"});
    EXPECT_EQ(root.status().field_path(), "$.typo");
  }
}

TEST(JsonCursor, RejectsNonFiniteNumbersCarriedInADocument) {
  json doc;
  doc["x"] = std::numeric_limits<double>::quiet_NaN();
  doc["y"] = std::numeric_limits<double>::infinity();
  const JsonCursor a = JsonCursor::Root(doc);
  a.Member("x").AsNumber();
  EXPECT_EQ(a.status().field_path(), "$.x");
  EXPECT_EQ(a.status().message(), "must be a finite number, got NaN");
  const JsonCursor b = JsonCursor::Root(doc);
  b.Member("y").AsNumber();
  EXPECT_EQ(b.status().message(), "must be a finite number, got inf");
}

TEST(CheckNumber, AnOptionValueGetsTheRuleAndTheMessageOfAJsonNumberAtItsOwnFieldPath) {
  const json doc = {{"x", -1.0}};
  const JsonCursor cursor = JsonCursor::Root(doc);
  cursor.Member("x").AsNumber(NumberRule::NonNegative());
  const Status from_option = CheckNumber("--drain-timeout", -1.0, NumberRule::NonNegative());
  EXPECT_EQ(from_option.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(from_option.field_path(), "--drain-timeout");
  EXPECT_EQ(from_option.message(), "must be >= 0 (got -1)");
  EXPECT_EQ(from_option.message(), cursor.status().message());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(CheckNumber("--t", nan, NumberRule::Any()).message(),
            "must be a finite number, got NaN");
  EXPECT_EQ(CheckNumber("--t", 0.0, NumberRule::Positive()).message(), "must be > 0 (got 0)");
  EXPECT_TRUE(CheckNumber("--t", 0.0, NumberRule::NonNegative()).ok());
}

TEST(JsonCursor, IntegersRejectFractionsAndOutOfRange) {
  const json doc = json::parse(R"({"a": 3.0, "b": 3.5, "c": 0})");
  const JsonCursor root = JsonCursor::Root(doc);
  EXPECT_EQ(root.Member("a").AsInteger(1, 10), 3);
  root.Member("b").AsInteger(1, 10);
  EXPECT_EQ(root.status().field_path(), "$.b");
  const JsonCursor again = JsonCursor::Root(doc);
  again.Member("c").AsInteger(1, 10);
  EXPECT_EQ(again.status().message(), "must be an integer in [1, 10] (got 0)");
}

TEST(FrequencyGridJson, RejectsANonIncreasingExplicitGridAtTheElement) {
  const json doc = json::parse(R"({"f": [1, 2, 2, 3]})");
  const JsonCursor root = JsonCursor::Root(doc);
  ReadFrequencyGrid(root.Member("f"));
  EXPECT_EQ(root.status().field_path(), "$.f[2]");
}

TEST(FrequencyGridJson, RejectsEmptyGridAndMaxBelowMin) {
  {
    const json doc = json::parse(R"({"f": []})");
    const JsonCursor root = JsonCursor::Root(doc);
    ReadFrequencyGrid(root.Member("f"));
    EXPECT_EQ(root.status().field_path(), "$.f");
  }
  {
    const json doc = json::parse(R"({"f": {"min": 10, "max": 1, "count": 5}})");
    const JsonCursor root = JsonCursor::Root(doc);
    ReadFrequencyGrid(root.Member("f"));
    EXPECT_EQ(root.status().field_path(), "$.f.max");
  }
}

TEST(FrequencyGridJson, BuildsALogGridFromItsSpec) {
  const json doc = json::parse(R"({"f": {"min": 1, "max": 100, "count": 3, "spacing": "log"}})");
  const JsonCursor root = JsonCursor::Root(doc);
  const auto grid = ReadFrequencyGrid(root.Member("f"));
  ASSERT_TRUE(root.ok()) << root.status().ToString();
  ASSERT_EQ(grid.size(), 3u);
  EXPECT_NEAR(grid[1], 10.0, 1e-12);
}

TEST(FrdJson, RoundTripsAndChecksShapes) {
  const json doc = json::parse(R"({"format": "frd/1", "inputs": ["u"], "outputs": ["y1", "y2"],
    "frequencies_rad_s": [1, 2],
    "experiments": [{"id": "a", "amplitude": 0.5,
      "re": [[[1], [2]], [[3], [4]]], "im": [[[0], [-1]], [[0.5], [0]]]}]})");
  const JsonCursor root = JsonCursor::Root(doc);
  const FrequencyResponseData data = ReadFrd(root);
  ASSERT_TRUE(root.ok()) << root.status().ToString();
  ASSERT_EQ(data.experiments.size(), 1u);
  EXPECT_EQ(data.experiments[0].response[1](0, 0), std::complex<double>(3, 0.5));
  EXPECT_EQ(WriteFrd(data), doc);

  json bad = doc;
  bad["experiments"][0]["im"][1][1] = json::array({1, 2});
  const JsonCursor bad_root = JsonCursor::Root(bad);
  ReadFrd(bad_root);
  EXPECT_EQ(bad_root.status().field_path(), "$.experiments[0].im[1][1]");
}

TEST(ParseJsonText, SyntaxErrorsAreInvalidArgumentNotExceptions) {
  auto parsed = ParseJsonText("{\"a\": ", "request.json");
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rdesign::io
