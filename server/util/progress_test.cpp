// The progress line's parts: percentage, bar, rate with its unit scaled, time left; and a rate
// that never rounds a slow render to "0.00".
#include "util/progress.h"

#include <gtest/gtest.h>

namespace frameless::progress {
namespace {

TEST(Progress, TheLineSaysHowFarHowFastAndHowLongIsLeft) {
  Task::State s;
  s.what = "rendering";
  s.unit = "rows";
  s.total = 400;
  s.done = 100;
  EXPECT_EQ(progress_line(s, 2.0, 10), "rendering [==>       ]  25%, 50 rows/s, 6 s left");
  EXPECT_EQ(progress_line(s, 2.0, 0), "rendering  25%, 50 rows/s, 6 s left");
  s.done = 400;
  EXPECT_EQ(progress_line(s, 8.0, 4), "rendering [====] 100%, 50 rows/s");
  s.done = 0;
  EXPECT_EQ(progress_line(s, 1.0, 0), "rendering   0%") << "no rate before the first count";
  s.unit = "";
  s.done = 200;
  s.total = 1000;
  EXPECT_EQ(progress_line(s, 100.0, 0), "rendering  20%, 6m40s left") << "no rate for a bare fraction";
  s.done = 2000;  // more than the total (a rounding reporter): capped
  EXPECT_EQ(progress_line(s, 1.0, 0), "rendering 100%");
}

TEST(Progress, RatesScaleTheirUnit) {
  EXPECT_EQ(format_rate(3.214e6, "rays"), "3.21 M rays/s");
  EXPECT_EQ(format_rate(41520, "rays"), "41.5 k rays/s");
  EXPECT_EQ(format_rate(12.4, "rays"), "12 rays/s");
  EXPECT_EQ(format_rate(0.0, "rays"), "0 rays/s");
}

}  // namespace
}  // namespace frameless::progress
