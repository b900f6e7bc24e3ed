// vhx: expand sparse stereo hints into denser ones.
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "apps/vhx/commands.h"
#include "vhx/config.h"

namespace {

void usage(std::FILE* f) {
  std::fprintf(
      f,
      "vhx %s: expansion of sparse stereo hints (WACV 2023)\n\n"
      "usage: vhx <command> [options]   (vhx <command> --help for its options)\n\n"
      "commands:\n"
      "  expand     expand one hint map (graph or linear), optionally with the left image\n"
      "  stereo     guided semi-global matching of a rectified pair (hints optional)\n"
      "%s"
      "  demo       a synthetic scene with exact ground truth, expanded both ways\n"
      "  eval       hints, density and error before and after expansion on stereo data\n"
      "  metrics    MAE and bad-t rates of a disparity map against ground truth\n"
      "  hints      simulate hints (corners or LiDAR-like) for scenes, write them as files\n"
      "  colorize   a picture of disparity or hint maps, one colour scale\n"
      "  info       what this build contains, and the GPU it would use\n",
      VHX_VERSION_STRING,
      VHX_CLI_WITH_EVAL ? ""
                        : "(built without OpenCV: demo, eval, metrics and hints are left out)\n");
}

int run(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return vhx_cli::kExitUsage;
  }
  const std::string cmd = argv[1];
  if (cmd == "-h" || cmd == "--help" || cmd == "help") {
    usage(stdout);
    return 0;
  }
  if (cmd == "--version" || cmd == "version") {
    std::printf("vhx %s\n", VHX_VERSION_STRING);
    return 0;
  }
  if (cmd == "expand") return vhx_cli::cmd_expand(argc, argv);
  if (cmd == "stereo") return vhx_cli::cmd_stereo(argc, argv);
#if VHX_CLI_WITH_EVAL
  if (cmd == "demo") return vhx_cli::cmd_demo(argc, argv);
  if (cmd == "eval") return vhx_cli::cmd_eval(argc, argv);
  if (cmd == "metrics") return vhx_cli::cmd_metrics(argc, argv);
  if (cmd == "hints") return vhx_cli::cmd_hints(argc, argv);
#else
  if (cmd == "demo" || cmd == "eval" || cmd == "metrics" || cmd == "hints")
    return vhx_cli::fail(cmd,
                         "this vhx was built without OpenCV, which the evaluation commands need "
                         "(install libopencv-dev and rebuild); expand, stereo, colorize and "
                         "info work with PFM, NPY, CSV and binary PPM/PGM files",
                         1);
#endif
  if (cmd == "colorize") return vhx_cli::cmd_colorize(argc, argv);
  if (cmd == "info") return vhx_cli::cmd_info(argc, argv);
  std::fprintf(stderr, "vhx: error: unknown command '%s' (see vhx --help)\n", cmd.c_str());
  return vhx_cli::kExitUsage;
}

}  // namespace

// No exception leaves the tool: the library returns errors as values, and
// anything else (an allocation in the tool itself) ends the command with one
// line and exit code 1. Outputs are written only at the end, all together,
// so a failure leaves none behind.
int main(int argc, char** argv) {
#if defined(__GLIBC__)
  // A frame's buffers (1-2 MB each) are above glibc's default mmap threshold,
  // so each one was mapped, page-faulted in and unmapped again: on a data set
  // that was most of the time (23.6 -> 134.6 KITTI frames/s on one core of the
  // build VM). Keep them on the heap, and keep freed memory for the next frame.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
  try {
    return run(argc, argv);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "vhx: error: out of memory\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vhx: error: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "vhx: error: unexpected failure\n");
  }
  return 1;
}
