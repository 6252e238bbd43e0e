// Checks that a sanitized build (MVIO_SANITIZE) really is instrumented: each mode commits one
// error that the sanitizers must report. Without the checks it would run to the end, and its
// test (tests/CMakeLists.txt), which passes only on the sanitizer's report, would fail. So a
// build folder whose flags were lost cannot pass the suite silently.
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: sanitizer_canary heap-overflow|use-after-free|int-overflow\n");
    return 2;
  }
  volatile int index = 8;  // volatile: the compiler cannot see the error at compile time
  if (std::strcmp(argv[1], "heap-overflow") == 0) {
    const auto a = std::make_unique<int[]>(8);
    std::printf("read %d\n", a[index]);
  } else if (std::strcmp(argv[1], "use-after-free") == 0) {
    int* p = new int[8];
    delete[] p;
    std::printf("read %d\n", p[index - 8]);
  } else if (std::strcmp(argv[1], "int-overflow") == 0) {
    volatile int big = std::numeric_limits<int>::max();
    std::printf("sum %d\n", big + (index - 7));
  } else {
    std::fprintf(stderr, "unknown mode %s\n", argv[1]);
    return 2;
  }
  std::printf("no sanitizer report\n");
  return 0;
}
