// The ThreadSanitizer test program's main (preset tsan). TBB runs on one thread here: its
// library is not instrumented, so TSan could not see the synchronisation of its worker
// threads and would report the engine's parallel passes as races. The threads under test are
// the application's own (std::thread, mutexes, condition variables: all seen by TSan).
#include <gtest/gtest.h>
#include <tbb/global_control.h>

int main(int argc, char** argv) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
