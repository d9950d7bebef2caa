#include "engine/warp_pacer.h"

#include <gtest/gtest.h>

namespace frameless::engine {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
using Clock = WarpPacer::Clock;

// A warp of `length` starting at `at`; returns its end.
Clock::time_point warp(WarpPacer& pacer, Clock::time_point at, Clock::duration length) {
  EXPECT_TRUE(pacer.may_warp(at)) << "the warp at " << (at - Clock::time_point{}).count() << " was refused";
  pacer.warped(at, at + length);
  return at + length;
}

const Clock::time_point t0 = Clock::time_point{} + seconds(1000);

TEST(WarpPacer, WarpsTakeAtMostAQuarterOfTheTime) {
  WarpPacer pacer;
  EXPECT_TRUE(pacer.may_warp(t0)) << "a View's first warp";
  const Clock::time_point end = warp(pacer, t0, milliseconds(4));
  EXPECT_FALSE(pacer.may_warp(end + milliseconds(11))) << "three times the last warp has not passed";
  EXPECT_TRUE(pacer.may_warp(end + milliseconds(12)));
  EXPECT_FALSE(pacer.paused());
}

TEST(WarpPacer, ThreeSlowWarpsPauseAndARetryFollowsAfterOneTwoFourSeconds) {
  WarpPacer pacer;
  Clock::time_point t = t0;
  t = warp(pacer, t, milliseconds(20)) + milliseconds(60);
  t = warp(pacer, t, milliseconds(20)) + milliseconds(60);
  EXPECT_FALSE(pacer.paused()) << "two slow warps are not yet a pattern";
  Clock::time_point end = warp(pacer, t, milliseconds(20));
  ASSERT_TRUE(pacer.paused());
  for (const seconds wait : {seconds(1), seconds(2), seconds(4), seconds(8)}) {
    EXPECT_FALSE(pacer.may_warp(end + wait - milliseconds(1))) << "before the retry after " << wait.count() << " s";
    end = warp(pacer, end + wait, milliseconds(20));  // the retry, slow again
    EXPECT_TRUE(pacer.paused());
  }
}

TEST(WarpPacer, TheWaitStopsGrowingAtSixtyFourSeconds) {
  WarpPacer pacer;
  Clock::time_point end = t0;
  for (int i = 0; i < 3; ++i) end = warp(pacer, end + milliseconds(200), milliseconds(50));
  for (const int wait : {1, 2, 4, 8, 16, 32, 64, 64, 64}) {
    EXPECT_FALSE(pacer.may_warp(end + seconds(wait) - milliseconds(1))) << "wait " << wait;
    end = warp(pacer, end + seconds(wait), milliseconds(50));
  }
}

TEST(WarpPacer, OneFastWarpEndsThePauseAndTheNextPauseWaitsOneSecondAgain) {
  WarpPacer pacer;
  Clock::time_point end = t0;
  for (int i = 0; i < 3; ++i) end = warp(pacer, end + milliseconds(100), milliseconds(30));
  end = warp(pacer, end + seconds(1), milliseconds(30));  // the first retry: the next waits 2 s
  end = warp(pacer, end + seconds(2), milliseconds(3));   // the machine's spike is over
  EXPECT_FALSE(pacer.paused()) << "the fastest of the last three is fast";
  EXPECT_TRUE(pacer.may_warp(end + milliseconds(9))) << "warping as often as a quarter of the time allows";
  // Three slow ones again: the retry comes after 1 s, not 4.
  for (int i = 0; i < 3; ++i) end = warp(pacer, end + milliseconds(100), milliseconds(30));
  ASSERT_TRUE(pacer.paused());
  EXPECT_TRUE(pacer.may_warp(end + seconds(1)));
}

}  // namespace
}  // namespace frameless::engine
