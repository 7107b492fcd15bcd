// The sculpting application's simulation (app/simulation.h) without a window: commands applied
// synchronously (as a replay runs) and on its own thread (as the window runs it), the
// publication the window draws from, and the thread's idle wait.
#include <arpa/inet.h>
#include <algorithm>
#include <chrono>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <cmath>
#include <thread>
#include <gtest/gtest.h>

#include "app/simulation.h"
#include "hands_support.h"
#include "vclay/hands_live.h"
#include "vclay/measure.h"
#include "vclay/scene.h"

namespace vclay {
namespace {

using app::Command;
using app::Published;
using app::Sculpt;
using app::Simulation;
using namespace std::chrono_literals;

// 32×32×30: the base's top at z = 6, a ball of radius 7 centred at (16, 16, 13).
Sculpt small_sculpt() {
  Result<Scene> sc = parse_scene(app::new_piece_json({{32, 32, 30}, 1.0, true}), "small");
  EXPECT_TRUE(std::holds_alternative<Scene>(sc));
  const Scene& scene = std::get<Scene>(sc);
  return Sculpt(build_state(scene), scene.params, scene.tools);
}

Command cmd(Command::Type t, double x = 16, double y = 16) {
  Command c;
  c.type = t;
  c.ray = {{x, y, 60.0}, {0, 0, -1}};
  c.view = c.ray.dir;
  return c;
}

// Polls the publication until `done` holds or `limit` passes; the last publication seen.
template <class F>
Published wait_for(Simulation& sim, std::chrono::milliseconds limit, F done) {
  const auto until = std::chrono::steady_clock::now() + limit;
  Published p = sim.published();
  while (!done(p) && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(5ms);
    p = sim.published();
  }
  return p;
}

TEST(AppSimulation, SynchronousStrokeTicksWithTheClockAndSettles) {
  Simulation sim(small_sculpt(), 30.0);
  const Published start = sim.published();
  ASSERT_TRUE(start.mesh);
  EXPECT_GT(start.mesh->vertex_count(), 0u);
  EXPECT_FALSE(start.busy);
  EXPECT_EQ(start.step, 0);
  EXPECT_EQ(start.size, glm::ivec3(32, 32, 30));

  sim.submit(cmd(Command::Begin), 1);  // applied at once: no thread
  EXPECT_TRUE(sim.published().busy);
  sim.advance_to(0.2);                 // the ticks due by 0.2 s at 30 per second
  EXPECT_EQ(sim.published().step, 6);
  sim.submit(cmd(Command::Move, 20, 16), 2);
  sim.advance_to(0.4);
  sim.submit(cmd(Command::End), 3);
  const double t = sim.settle(1000);
  const Published end = sim.published();
  EXPECT_FALSE(end.busy);
  EXPECT_EQ(end.seq, 3u);
  EXPECT_GT(end.step, 12);
  EXPECT_NEAR(t, end.step / 30.0, 1e-9);
  EXPECT_GT(end.version, start.version);
  EXPECT_NEAR(end.mass, start.mass, 1e-5 * start.mass);
  EXPECT_EQ(end.undo, 1u);
  EXPECT_TRUE(end.dirty);
  // The saved copy and the save's bookkeeping.
  auto [copy, changes] = sim.copy_state();
  EXPECT_EQ(copy.step, end.step);
  sim.mark_saved_if(changes);
  EXPECT_FALSE(sim.published().dirty);
}

TEST(AppSimulation, ThreadStepsAStrokeThenIdles) {
  Simulation sim(small_sculpt(), 200.0);
  int wakes = 0;
  sim.on_publish = [&wakes] { ++wakes; };
  sim.start_thread();
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(sim.published().step, 0);  // nothing to do: no step
  sim.submit(cmd(Command::Begin), 1);
  wait_for(sim, 20s, [](const Published& p) { return p.step >= 3; });
  sim.submit(cmd(Command::Move, 20, 16), 2);
  sim.submit(cmd(Command::End), 3);
  const Published end = wait_for(sim, 60s, [](const Published& p) { return !p.busy && p.seq == 3; });
  EXPECT_FALSE(end.busy);
  EXPECT_EQ(end.seq, 3u);
  EXPECT_GE(end.step, 3);
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(sim.published().step, end.step);  // at rest: no more steps
  sim.stop();
  EXPECT_GT(wakes, 0);
}

// An edit made between ticks that leaves the clay settling (a paste: Sculpt::busy) while the
// thread is idle at rest: the thread wakes and steps the clay to rest with no further input
// (it used to wait for a command, so the paste's settling stalled until the cursor moved).
TEST(AppSimulation, PasteSettlesWithoutFurtherInput) {
  Simulation sim(small_sculpt(), 100.0);
  sim.start_thread();
  // The thread idle: a hover over the clay, applied and published (its ghost beside the base's).
  const std::size_t ghosts = sim.published().ghosts.size();
  sim.submit(cmd(Command::Hover));
  ASSERT_GT(wait_for(sim, 20s, [&](const Published& p) { return p.ghosts.size() > ghosts; }).ghosts.size(), ghosts);
  std::this_thread::sleep_for(100ms);
  const Published before = sim.published();
  ASSERT_FALSE(before.busy);
  ASSERT_EQ(before.step, 0);
  // The ball's upper half pasted 4 cells higher (as the panel's Paste does, through edit).
  std::string err;
  const bool pasted = sim.edit([&](Sculpt& sc) { return sc.paste(sc.copy({9, 9, 14}, {23, 23, 21}), {9, 9, 18}, &err); });
  ASSERT_TRUE(pasted) << err;
  EXPECT_TRUE(sim.published().busy);
  const Published end = wait_for(sim, 20s, [](const Published& p) { return !p.busy; });
  EXPECT_GT(end.step, 0) << "no step after the paste";
  EXPECT_FALSE(end.busy) << "still settling 20 s after the paste, at step " << end.step;
  EXPECT_GT(end.mass, before.mass);
}


// Hands in the application (issue 18, item 5): a recording replayed on the default ball, the
// steps following its timestamps (synchronously here, as a replay runs): the poke's three
// dents as `vclay run --hand` makes them, the bones published as ghosts while the hand is there,
// none once the recording is over, and the clay then settles.
namespace handsapp {

using test::kCentre;
using test::kR;

Sculpt hand_ball() {
  const Scene scene = test::ball_on_base();
  return Sculpt(build_state(scene), scene.params, scene.tools);
}

}  // namespace handsapp

TEST(AppSimulation, AReplayedHandPokesTheBallAndIsDrawn) {
  using namespace handsapp;
  Simulation sim(hand_ball(), 30.0);
  const std::size_t fixed = sim.published().ghosts.size();  // the base
  sim.set_hand_replay(*synth_gesture("poke", kCentre, kR), HandTransform{});
  sim.advance_to(1.0);
  const Published during = sim.published();
  EXPECT_EQ(during.ghosts.size(), fixed + 24);  // the hand's 24 bones
  EXPECT_TRUE(during.busy);
  sim.advance_to(4.6);  // the recording's 4.5 s and a step
  EXPECT_EQ(sim.published().ghosts.size(), fixed);
  sim.settle(400);
  auto [s, changes] = sim.copy_state();
  (void)changes;
  Result<Scene> sc = parse_scene(R"({"grid": {"size": [48, 48, 44]}, "clay": [{"shape": "sphere", "center": [24, 24, 17], "radius": 11}]})", "b");
  const State start = build_state(std::get<Scene>(sc));
  int dents = 0;
  const std::array<double, 3> depth = test::poke_dents(start, s);
  for (int k = 0; k < 3; ++k) {
    std::printf("app hand poke %d: dent %.2f cells deep\n", k + 1, depth[std::size_t(k)]);
    dents += depth[std::size_t(k)] > 1.0;
  }
  EXPECT_EQ(dents, 3);
  EXPECT_FALSE(sim.published().busy);
  EXPECT_NEAR(sim.published().mass, total_mass(start), 1e-5 * total_mass(start));
  EXPECT_EQ(sim.published().undo, 1u);  // the hands' work: one undoable edit
}

// Live: the simulation's thread takes frames from the UDP socket while it runs; a pinching
// hand's thumb and index bones are drawn highlighted (their ghosts' colour) while they grab;
// every datagram is kept.
TEST(AppSimulation, LiveHandsOverUdpAreTakenAndTheGripIsShown) {
  using namespace handsapp;
  Simulation sim(hand_ball(), 60.0);
  auto rx = HandReceiver::open(HandLiveOptions{});
  ASSERT_TRUE(std::holds_alternative<HandReceiver>(rx));
  const int port = std::get<HandReceiver>(rx).port();
  sim.set_hand_live(std::get<HandReceiver>(std::move(rx)), HandTransform{});
  sim.start_thread();
  const HandRecording pinch = *synth_gesture("pinch", kCentre, kR);
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(std::uint16_t(port));
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  auto grabbing_now = [&] {
    std::size_t n = 0;
    for (const app::Ghost& g : sim.published().ghosts) n += g.colour.r == 1.0f && g.colour.g == 0.55f;
    return n;
  };
  const auto start = std::chrono::steady_clock::now();
  std::size_t most_grabbing = 0;
  for (const HandFrame& f : pinch.frames) {
    std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(f.t)));
    const std::string d = hand_frame_json(f);
    ::sendto(fd, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
    most_grabbing = std::max(most_grabbing, grabbing_now());
  }
  // then the hand holds its pinch (its last frame, sent on at 10 a second) until a step has
  // drawn the grip: a slow build (a sanitizer's) takes seconds a step, and live hands follow
  // the wall clock, so a pinch that had already ended would not be seen. The held frames are
  // stamped with the wall clock too: stamped 0.1 s apart, a loaded machine's slower loop let
  // them fall behind it until the receiver took the hands for gone (a TSan run with both cores
  // busy: 13 steps in 122 s, no grip drawn)
  HandFrame held = pinch.frames.back();
  const auto until = std::chrono::steady_clock::now() + 120s;
  Published last = sim.published();
  while (std::chrono::steady_clock::now() < until) {
    most_grabbing = std::max(most_grabbing, grabbing_now());
    last = sim.published();
    if (most_grabbing >= 4 && last.hand_frames >= std::int64_t(pinch.frames.size())) break;
    std::this_thread::sleep_for(100ms);
    held.t = std::max(held.t + 0.05, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    const std::string d = hand_frame_json(held);
    ::sendto(fd, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  }
  ::close(fd);
  const std::optional<HandReceiverStats> st = sim.hand_stats();
  sim.stop();
  ASSERT_TRUE(st);
  std::printf("live hands in the app: %lld datagrams, %lld kept; at most %zu bones drawn grabbing; %d steps\n",
              (long long)st->datagrams, (long long)st->accepted, most_grabbing, sim.published().step);
  EXPECT_GE(st->accepted, std::int64_t(pinch.frames.size()));
  EXPECT_EQ(st->accepted, st->datagrams);  // none refused
  EXPECT_EQ(last.hand_refused, 0);
  EXPECT_EQ(most_grabbing, 4u);  // thumb-2, thumb-3, index-3, index-4
  EXPECT_GT(sim.published().step, 0);
}

// Calibration (issue 18, item 3): a hand in a tracker's space (metres, its origin elsewhere)
// becomes, at the panel's Calibrate, a hand 0.45 × the piece's narrower side long (21.6 cells
// here) with its palm over the piece's middle, a quarter of its length above the clay's top.
TEST(AppSimulation, CalibrationPutsATrackersHandOverThePiece) {
  using namespace handsapp;
  Simulation sim(hand_ball(), 30.0);
  EXPECT_FALSE(sim.calibrate_hands());  // no hand seen yet
  HandRecording rec = *synth_gesture("poke", kCentre, kR);
  for (HandFrame& f : rec.frames)
    for (Hand& h : f.hands)
      for (Joint& j : h.joints) {
        j.pos = 0.01 * j.pos + glm::dvec3(0.3, -0.2, 1.1);
        j.radius *= 0.01;
      }
  sim.set_hand_replay(rec, HandTransform{});
  sim.advance_to(0.2);  // ticks 1–6: the hands of times 0 … 5/30
  const std::optional<HandTransform> x = sim.calibrate_hands();
  ASSERT_TRUE(x);
  const Hand h = *sample_hands(rec, 5.0 / 30.0)[Hand::Right];
  const glm::dvec3 palm = to_world(*x, h.joints[kPalm].pos);
  const double length = glm::length(to_world(*x, h.joints[kMiddleTip].pos) - to_world(*x, h.joints[kWrist].pos));
  std::printf("calibrated: scale %.2f, the hand %.2f cells long, its palm at (%.2f, %.2f, %.2f)\n", x->scale, length, palm.x, palm.y,
              palm.z);
  EXPECT_NEAR(length, 0.45 * 48, 1e-9);
  EXPECT_NEAR(palm.x, 24.0, 1e-9);
  EXPECT_NEAR(palm.y, 24.0, 1e-9);
  EXPECT_NEAR(palm.z, 28.0 + 0.25 * 0.45 * 48, 1e-9);  // the ball's top over the middle: z = 28
  sim.advance_to(0.5);
  EXPECT_EQ(sim.published().ghosts.size(), 1u + 24u);  // the base and the calibrated hand
  EXPECT_EQ(sim.hand_transform().scale, x->scale);
}

// Calibration with the tracker's axes (issue 18, item 3): a hand held flat, palm down, in an
// OpenXR-like tracker's space (metres, y up, fingers along −z, 1.1 m away), calibrated with the
// view's forward +y: afterwards its fingers (wrist to middle tip) point along +y and the back
// of the hand along +z, exactly; it is as long and over the same place as without the turn.
TEST(AppSimulation, CalibrationTurnsAFlatHandToPointIntoTheView) {
  using namespace handsapp;
  Simulation sim(hand_ball(), 30.0);
  HandRecording rec = *synth_gesture("grasp", kCentre, kR);  // its first frame: a flat hand, fingers +x, back +z
  rec.frames.resize(1);
  // world → tracker: x → −z, y → −x, z → y (a proper rotation), in metres, then moved away
  auto tracker = [](const glm::dvec3& p) { return 0.01 * glm::dvec3(-p.y, p.z, -p.x) + glm::dvec3(0.3, -0.2, 1.1); };
  for (Hand& h : rec.frames[0].hands)
    for (Joint& j : h.joints) {
      j.pos = tracker(j.pos);
      j.radius *= 0.01;
    }
  sim.set_hand_replay(rec, HandTransform{});
  sim.advance_to(0.05);
  const std::optional<HandTransform> x = sim.calibrate_hands(glm::dvec3(0.0, 2.0, -0.7));  // a view looking down along +y: horizontally +y
  ASSERT_TRUE(x);
  const Hand& h = rec.frames[0].hands[0];
  const glm::dvec3 f = glm::normalize(to_world(*x, h.joints[kMiddleTip].pos) - to_world(*x, h.joints[kWrist].pos));
  const glm::dvec3 across = to_world(*x, h.joints[kIndexProximal].pos) - to_world(*x, h.joints[kIndexProximal + 15].pos);
  const glm::dvec3 back = glm::normalize(glm::cross(f, across));
  const double length = glm::length(to_world(*x, h.joints[kMiddleTip].pos) - to_world(*x, h.joints[kWrist].pos));
  const glm::dvec3 palm = to_world(*x, h.joints[kPalm].pos);
  std::printf("calibrated with the turn: rotation (%.1f, %.1f, %.1f)°, fingers (%.3f, %.3f, %.3f), back (%.3f, %.3f, %.3f), %.2f cells "
              "long, palm (%.2f, %.2f, %.2f)\n",
              x->rotation.x, x->rotation.y, x->rotation.z, f.x, f.y, f.z, back.x, back.y, back.z, length, palm.x, palm.y, palm.z);
  EXPECT_NEAR(glm::length(f - glm::dvec3(0, 1, 0)), 0.0, 1e-9);
  EXPECT_NEAR(glm::length(back - glm::dvec3(0, 0, 1)), 0.0, 1e-6);  // (the knuckles' line is not quite square to the fingers)
  EXPECT_NEAR(length, 0.45 * 48, 1e-9);
  EXPECT_NEAR(palm.x, 24.0, 1e-9);
  EXPECT_NEAR(palm.y, 24.0, 1e-9);
  // a forward straight down has no horizontal direction: no calibration
  EXPECT_FALSE(sim.calibrate_hands(glm::dvec3(0, 0, -1)));
}

}  // namespace
}  // namespace vclay
