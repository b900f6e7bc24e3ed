// The vhx tool, run as a user runs it: errors are one line that names the
// problem, outputs are written whole or not at all, inputs are never
// overwritten.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "vhx/backend.h"
#include "vhx/graph.h"
#include "vhx/io.h"

namespace fs = std::filesystem;

namespace {

struct Result {
  int code = -1;
  std::string out, err;
};

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

class Cli : public testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() / ("vhx-cli-test-" + std::to_string(::getpid()) + "-" +
                                     testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // A small hint map and a matching image.
    vhx::HintMap h(20, 30);
    h.at(5, 5) = 10.f;
    h.at(5, 11) = 12.f;
    h.at(12, 20) = 7.f;
    h.at(15, 22) = 7.5f;
    ASSERT_TRUE(vhx::write_hints(file("hints.pfm"), h.view()).ok());
    vhx::Image img(20, 30, 3, 90);
    ASSERT_TRUE(vhx::write_image(file("left.png"), img).ok());
    vhx::Image small(19, 30, 3, 90);
    ASSERT_TRUE(vhx::write_image(file("small.png"), small).ok());
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string file(const std::string& name) const { return (dir_ / name).string(); }

  Result vhx(const std::string& args) const {
    const std::string out = file("stdout.txt"), err = file("stderr.txt");
    const std::string cmd = "cd '" + dir_.string() + "' && '" VHX_CLI_PATH "' " + args + " >'" +
                            out + "' 2>'" + err + "'";
    const int status = std::system(cmd.c_str());
    Result r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    fs::remove(out);
    fs::remove(err);
    return r;
  }
  std::vector<std::string> listing() const {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir_)) v.push_back(e.path().filename().string());
    std::sort(v.begin(), v.end());
    return v;
  }
  static int lines(const std::string& s) {
    return static_cast<int>(std::count(s.begin(), s.end(), '\n'));
  }

  fs::path dir_;
};

TEST_F(Cli, ExpandWritesTheLibrarysResultAndStats) {
  Result r =
      vhx("expand --hints hints.pfm --image left.png --out out.npy --stats st.json --viz v.png");
  ASSERT_EQ(r.code, 0) << r.err;
  vhx::HintMap in, got;
  ASSERT_TRUE(vhx::read_hints(file("hints.pfm"), &in).ok());
  ASSERT_TRUE(vhx::read_hints(file("out.npy"), &got).ok());
  vhx::HintMap want(in.rows(), in.cols());
  vhx::Image img;
  ASSERT_TRUE(vhx::read_image(file("left.png"), &img).ok());
  const vhx::ImageView iv = img.view();
  vhx::ExpandStats st;
  ASSERT_TRUE(vhx::graph_expand(in.view(), &iv, want.view(), vhx::GraphOptions{}, &st).ok());
  EXPECT_EQ(got.values(), want.values());
  const std::string json = slurp(file("st.json"));
  for (const char* key : {"\"nodes\": 4", "\"edges\": 2", "\"filled\": ", "\"method\": \"graph\"",
                          "\"backend\": \"cpu\"", "\"expand_ms\": "}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  EXPECT_NE(json.find("\"filled\": " + std::to_string(st.filled)), std::string::npos) << json;
  EXPECT_TRUE(fs::file_size(file("v.png")) > 100);
}

TEST_F(Cli, LinearWithOptions) {
  Result r =
      vhx("expand --hints hints.pfm --out out.pfm --method linear --tiles 4,8 --no-extrapolate "
          "--border-tiles --stats st.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string json = slurp(file("st.json"));
  EXPECT_NE(json.find("\"tiles\": [4, 8]"), std::string::npos) << json;
  EXPECT_NE(json.find("\"extrapolate\": false"), std::string::npos) << json;
}

TEST_F(Cli, UsageErrorsNameTheOption) {
  struct Case {
    const char* args;
    const char* needle;
  };
  const Case cases[] = {
      {"expand --out o.pfm", "--hints IN is required"},
      {"expand --hints hints.pfm", "--out OUT is required"},
      {"expand --hints hints.pfm --out o.pfm --radius abc", "--radius: 'abc' is not a number"},
      {"expand --hints hints.pfm --out o.pfm --bogus 1", "unknown option --bogus"},
      {"expand --hints hints.pfm --out o.pfm --method cubic", "--method: 'cubic'"},
      {"expand --hints hints.pfm --out o.pfm --order 4d", "--order: '4d'"},
      {"expand --hints hints.pfm --out o.pfm --tiles 8,x", "--tiles"},
      {"expand --hints hints.pfm --out o.tiff", "unknown extension"},
      {"expand --hints hints.pfm --out o.pfm --backend tpu", "--backend: 'tpu'"},
      {"expand --hints hints.pfm --out o.pfm --radius", "--radius needs a value"},
      {"frobnicate", "unknown command 'frobnicate'"},
  };
  for (const Case& c : cases) {
    Result r = vhx(c.args);
    EXPECT_EQ(r.code, 2) << c.args;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.args << " -> " << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
  }
}

TEST_F(Cli, BadInputsAreOneLineErrorsNamingTheFile) {
  Result r = vhx("expand --hints missing.pfm --out o.pfm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing.pfm"), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.err), 1);

  std::ofstream(file("trunc.pfm")) << "Pf\n30 20\n-1\nabc";
  r = vhx("expand --hints trunc.pfm --out o.pfm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("trunc.pfm: truncated"), std::string::npos) << r.err;

  r = vhx("expand --hints hints.pfm --image small.png --out o.pfm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(
      r.err.find("size mismatch: the hints hints.pfm are 30x20 but the image small.png is 30x19"),
      std::string::npos)
      << r.err;

  r = vhx("expand --hints hints.pfm --out o.pfm --radius -3");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("radius must be finite and > 0 (got -3)"), std::string::npos) << r.err;

  std::ofstream(file("h.csv")) << "1,2,3\n";
  r = vhx("expand --hints h.csv --out o.pfm");
  EXPECT_NE(r.err.find("--size"), std::string::npos) << r.err;
  r = vhx("expand --hints h.csv --size 30x20 --out o.pfm");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(file("o.pfm.tmp")));
}

// Issue 9's hostile inputs: sizes a file or an option claims are checked
// against a documented cap before anything is allocated. The tool exits 1
// (2 for an option) with one line naming the file or option, and leaves no
// output behind.
TEST_F(Cli, ClaimedSizesBeyondTheCapAreRefusedWithoutAllocating) {
  const std::vector<std::string> before = listing();
  {
    std::ofstream f(file("huge.csv"));
    f << "# vhx hints rows=1048576 cols=1048576\n1,2,3\n";  // 45 bytes
  }
  Result r = vhx("expand --hints huge.csv --out o.pfm --stats st.json");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("huge.csv: a 1048576x1048576 map"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2^28"), std::string::npos) << r.err;

  r = vhx("expand --hints hints.pfm --size 1000000x1000000 --out o.pfm");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("--size 1000000x1000000"), std::string::npos) << r.err;
  r = vhx("expand --hints h.csv --size 99999999999x2 --out o.pfm");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--size"), std::string::npos) << r.err;

  // A PFM and an NPY whose headers claim more than the file holds.
  std::ofstream(file("big.pfm")) << "Pf\n1048576 1048576\n-1\nabcd";
  r = vhx("expand --hints big.pfm --out o.pfm");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("big.pfm"), std::string::npos) << r.err;
  std::string npy("\x93NUMPY\x01\x00", 8);
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (1048576, 1048576), }";
  header.append(64 - (10 + header.size() + 1) % 64, ' ');
  header.push_back('\n');
  npy.push_back(static_cast<char>(header.size() & 0xff));
  npy.push_back(static_cast<char>(header.size() >> 8));
  npy += header + "abcd";
  std::ofstream(file("big.npy"), std::ios::binary) << npy;
  r = vhx("expand --hints big.npy --out o.pfm");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("big.npy"), std::string::npos) << r.err;
  std::vector<std::string> after = listing();
  for (const char* f : {"huge.csv", "big.pfm", "big.npy", "h.csv"}) {
    after.erase(std::remove(after.begin(), after.end(), f), after.end());
  }
  EXPECT_EQ(after, before) << "an output (or a temporary file) was left behind";
}

// vhx stereo: a synthetic pair (a random texture shifted by 6 px) is
// matched; bad pairs and options are one-line errors naming the problem.
TEST_F(Cli, StereoMatchesAPairAndRefusesBadOnes) {
  vhx::Image right(40, 64, 1), left(40, 64, 1), colour(40, 64, 3, 50);
  std::mt19937 rng(3);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 64; ++x) right.px(y, x)[0] = static_cast<std::uint8_t>(rng() & 0xff);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 64; ++x) left.px(y, x)[0] = right.px(y, std::max(0, x - 6))[0];
  ASSERT_TRUE(vhx::write_image(file("l.png"), left).ok());
  ASSERT_TRUE(vhx::write_image(file("r.png"), right).ok());
  ASSERT_TRUE(vhx::write_image(file("c.png"), colour).ok());
  std::ofstream(file("hints.csv")) << "# vhx hints rows=40 cols=64\n20,30,6\n10,40,6.2\n";
  Result r =
      vhx("stereo --left l.png --right r.png --out d.pfm --max-disparity 16 --hints hints.csv "
          "--stats st.json --viz v.png");
  ASSERT_EQ(r.code, 0) << r.err;
  vhx::HintMap d;
  ASSERT_TRUE(vhx::read_hints(file("d.pfm"), &d).ok());
  int right_px = 0, valid = 0;
  for (int y = 0; y < 40; ++y)
    for (int x = 12; x < 64; ++x) {
      valid += d.at(y, x) > 0.f;
      right_px += std::fabs(d.at(y, x) - 6.f) <= 1.f;
    }
  EXPECT_GT(right_px, 40 * 52 * 9 / 10) << "of " << valid << " valid";
  EXPECT_NE(slurp(file("st.json")).find("\"guidance\": \"gsm\""), std::string::npos);
  EXPECT_TRUE(fs::exists(file("v.png")));

  r = vhx("stereo --left l.png --right small.png --out e.pfm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(
      r.err.find(
          "size mismatch: the left image l.png is 64x40 but the right image small.png is 30x19"),
      std::string::npos)
      << r.err;
  r = vhx("stereo --left l.png --right c.png --out e.pfm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("give a grey pair or a colour pair"), std::string::npos) << r.err;
  r = vhx("stereo --left l.png --right r.png --out e.pfm --max-disparity 300");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--max-disparity"), std::string::npos) << r.err;
  r = vhx("stereo --left l.png --right r.png --out e.pfm --hints hints.pfm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("the hints hints.pfm are 30x20 but the images are 64x40"), std::string::npos)
      << r.err;
  r = vhx("stereo --left l.png --right r.png --out e.pfm --paths 6");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_FALSE(fs::exists(file("e.pfm")));
}

// A data set: every file under --hints-dir expanded into --out-dir with the
// same relative paths; a bad file is reported and the rest go on (exit 1);
// a second run skips what is complete; the input folder is never the output.
TEST_F(Cli, ExpandsAWholeFolderResumesAndReportsFailures) {
  fs::create_directories(dir_ / "set" / "a");
  fs::create_directories(dir_ / "set" / "b");
  for (int k = 0; k < 6; ++k) {
    fs::copy_file(file("hints.pfm"),
                  dir_ / "set" / (k % 2 ? "a" : "b") / ("f" + std::to_string(k) + ".pfm"));
  }
  std::ofstream(dir_ / "set" / "a" / "broken.pfm") << "Pf\n30 20\n-1\nxx";
  Result r = vhx("expand --hints-dir set --out-dir out --format npy --jobs 2");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("broken.pfm"), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.out.find("6 file(s) expanded"), std::string::npos) << r.out;
  vhx::HintMap want(20, 30), got;
  vhx::HintMap in;
  ASSERT_TRUE(vhx::read_hints(file("hints.pfm"), &in).ok());
  ASSERT_TRUE(vhx::graph_expand(in.view(), nullptr, want.view(), vhx::GraphOptions{}).ok());
  ASSERT_TRUE(vhx::read_hints((dir_ / "out" / "a" / "f1.npy").string(), &got).ok());
  EXPECT_EQ(got.values(), want.values());
  EXPECT_FALSE(fs::exists(dir_ / "out" / "a" / "broken.npy"));
  r = vhx("expand --hints-dir set --out-dir out --format npy");
  EXPECT_NE(r.out.find("6 already done and skipped"), std::string::npos) << r.out;
  // An empty output (what a power loss can leave after --no-fsync) is redone.
  std::ofstream(dir_ / "out" / "a" / "f1.npy", std::ios::trunc).close();
  r = vhx("expand --hints-dir set --out-dir out --format npy");
  EXPECT_NE(r.out.find("1 file(s) expanded"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("5 already done and skipped"), std::string::npos) << r.out;
  ASSERT_TRUE(vhx::read_hints((dir_ / "out" / "a" / "f1.npy").string(), &got).ok());
  EXPECT_EQ(got.values(), want.values());
  r = vhx("expand --hints-dir set --out-dir set");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("never overwritten"), std::string::npos) << r.err;
  r = vhx("expand --hints-dir set --out o.pfm");
  EXPECT_EQ(r.code, 2);
}

// --batch: the batched path (the GPU's, here on the CPU backend), whose
// writers run on threads of their own, gives the same files as the per-file
// path, and reports the broken file the same way. Two shapes, interleaved, and
// partial batches: its reused batch buffers change shape mid-run (as do the
// per-file path's CPU workspaces, one a worker, which the batched path does
// not use).
TEST_F(Cli, BatchedFolderEqualsPerFileFolder) {
  fs::create_directories(dir_ / "set");
  for (int k = 0; k < 9; ++k)
    fs::copy_file(file("hints.pfm"), dir_ / "set" / ("f" + std::to_string(k) + ".pfm"));
  std::mt19937 rng(5);
  for (int k = 0; k < 7; ++k) {
    vhx::HintMap h(17, 23);
    for (float& v : h.values())
      if (rng() % 7 == 0) v = 1.f + static_cast<float>(rng() % 300) / 10.f;
    ASSERT_TRUE(
        vhx::write_hints((dir_ / "set" / ("g" + std::to_string(k) + ".pfm")).string(), h.view())
            .ok());
  }
  // A map of no pixel (0 columns) is valid input, in a batch of its own shape.
  std::ofstream(dir_ / "set" / "h0.pfm") << "Pf\n0 5\n-1\n";
  std::ofstream(dir_ / "set" / "broken.pfm") << "Pf\n30 20\n-1\nxx";
  Result a = vhx("expand --hints-dir set --out-dir one --radius 5 --jobs 2");
  Result b = vhx("expand --hints-dir set --out-dir many --radius 5 --jobs 3 --batch 4 --no-fsync");
  EXPECT_EQ(a.code, 1);
  EXPECT_EQ(b.code, 1);
  EXPECT_NE(b.err.find("broken.pfm"), std::string::npos) << b.err;
  EXPECT_EQ(lines(b.err), 1) << b.err;
  EXPECT_NE(b.out.find("17 file(s) expanded"), std::string::npos) << b.out;
  // Where the time went, the line before the summary: per frame for both
  // paths (the batched one's copies into its batches too), and the expanding
  // threads' shares (which sum to 100%) for the batched one only.
  auto where = [](const std::string& out) {
    const std::size_t at = out.find("vhx expand: reading ");
    return at == std::string::npos ? std::string() : out.substr(at, out.find('\n', at) - at);
  };
  const std::string wa = where(a.out), wb = where(b.out);
  EXPECT_NE(wa.find("ms a frame, expanding "), std::string::npos) << a.out;
  EXPECT_EQ(wa.find("expanding threads"), std::string::npos) << a.out;
  EXPECT_EQ(wa.find("copying"), std::string::npos) << a.out;
  double rd = 0, cp = 0, xp = 0, wt = 0;
  ASSERT_EQ(std::sscanf(wb.c_str(),
                        "vhx expand: reading %lf ms a frame, copying into batches %lf, expanding "
                        "%lf, writing %lf (thread time)",
                        &rd, &cp, &xp, &wt),
            4)
      << wb;
  EXPECT_GT(rd + cp + xp + wt, 0.0) << wb;
  double ex = 0, wr = 0, ww = 0;
  const std::size_t at = wb.find("the expanding threads: ");
  ASSERT_NE(at, std::string::npos) << b.out;
  ASSERT_EQ(std::sscanf(wb.c_str() + at,
                        "the expanding threads: %lf%% expanding, %lf%% waiting for filled "
                        "batches, %lf%% waiting for the writers",
                        &ex, &wr, &ww),
            3)
      << wb;
  EXPECT_NEAR(ex + wr + ww, 100.0, 2.0) << wb;
  EXPECT_LT(b.out.find("the expanding threads"), b.out.find("17 file(s) expanded")) << b.out;
  for (int k = 0; k < 17; ++k) {
    const std::string name =
        k == 16 ? "h0.pfm" : (k < 9 ? "f" : "g") + std::to_string(k < 9 ? k : k - 9) + ".pfm";
    const std::string want = slurp((dir_ / "one" / name).string());
    EXPECT_FALSE(want.empty()) << name;
    EXPECT_EQ(slurp((dir_ / "many" / name).string()), want) << name;
  }
  EXPECT_FALSE(fs::exists(dir_ / "many" / "broken.pfm"));
  if (!vhx::cuda_status().ok()) {  // without a GPU, --backend cuda fails once, up front
    Result c = vhx("expand --hints-dir set --out-dir gpu --backend cuda");
    EXPECT_EQ(c.code, 1);
    EXPECT_EQ(lines(c.err), 1) << c.err;
    EXPECT_FALSE(fs::exists(dir_ / "gpu"));
  } else {  // CUDA batches (through pinned batch buffers) write what the CPU wrote
    Result c = vhx("expand --hints-dir set --out-dir gpu --backend cuda --batch 4 --no-fsync");
    EXPECT_EQ(c.code, 1);
    EXPECT_NE(c.err.find("broken.pfm"), std::string::npos) << c.err;
    for (int k = 0; k < 17; ++k) {
      const std::string name =
          k == 16 ? "h0.pfm" : (k < 9 ? "f" : "g") + std::to_string(k < 9 ? k : k - 9) + ".pfm";
      EXPECT_EQ(slurp((dir_ / "gpu" / name).string()), slurp((dir_ / "one" / name).string()))
          << name;
    }
  }
}

// Memory running out never ends the tool with an exception or an abort: a
// data set of KITTI-sized maps under address-space limits from nothing
// left to plenty, both paths. Each run exits 0 or 1 with one-line errors
// naming the file (or, where not even a thread starts, one line saying so),
// and nothing says an exception escaped.
// Before the out-of-memory Status was made without allocating, runs between
// 250 and 450 MB aborted (std::bad_alloc thrown in a catch block) or
// terminated (a thread that could not start while others ran). Limits too
// small for the tool to start at all (below `vhx --version`'s floor) are
// skipped.
TEST_F(Cli, RunningOutOfMemoryNeverAborts) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "the sanitizers' shadow memory needs more address space than the limits give";
#else
  fs::create_directories(dir_ / "big");
  std::mt19937 rng(11);
  for (int k = 0; k < 24; ++k) {
    vhx::HintMap h(375, 1242);
    for (int n = 0; n < 4000; ++n)
      h.view().row(static_cast<int>(rng() % 375))[rng() % 1242] =
          1.f + static_cast<float>(rng() % 600) / 10.f;
    ASSERT_TRUE(
        vhx::write_hints((dir_ / "big" / ("f" + std::to_string(k) + ".pfm")).string(), h.view())
            .ok());
  }
  // Below some limit the tool cannot start: the loader cannot map a
  // library, or a library's static initialiser throws before vhx's main
  // runs (Debian's libgdcmDICT, which OpenCV loads, terminates on
  // std::bad_alloc in a band of a few MB just above the loader's failures:
  // 198-200 MB for the CUDA build of 7b973da). That floor is where
  // `vhx --version` starts to succeed (three limits in a row); the runs
  // below it say nothing about vhx.
  int floor_mb = 100;
  for (int mb = 100, ok = 0; mb <= 700 && ok < 3; mb += 2) {
    const std::string cmd = "ulimit -v " + std::to_string(mb * 1024) +
                            " && '" VHX_CLI_PATH "' --version >/dev/null 2>&1";
    const int status = std::system(cmd.c_str());
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      if (ok++ == 0) floor_mb = mb;
    } else {
      ok = 0;
    }
  }
  int aborted = 0, ran = 0;
  for (const char* mode : {"", "--batch 4"}) {
    for (int mb = 100; mb <= 700; mb += 20) {
      if (mb < floor_mb) continue;  // vhx never started
      fs::remove_all(dir_ / "out");
      const std::string cmd = "cd '" + dir_.string() + "' && ulimit -v " +
                              std::to_string(mb * 1024) +
                              " && '" VHX_CLI_PATH
                              "' expand --hints-dir big --out-dir out --radius 20 --no-fsync "
                              "--jobs 8 " +
                              mode + " >'" + file("o.txt") + "' 2>'" + file("e.txt") + "'";
      const int status = std::system(cmd.c_str());
      const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      const std::string err = slurp(file("e.txt"));
      if (code == 127 && err.find("error while loading shared libraries") != std::string::npos)
        continue;  // the loader's, before vhx runs
      ++ran;
      if (code != 0 && code != 1) ++aborted;
      EXPECT_TRUE(code == 0 || code == 1) << mode << " at " << mb << " MB: exit " << code << "\n"
                                          << err;
      // (A library the tool loads may print its own line when it cannot
      // allocate at start-up; an exception that left the tool shows so.)
      EXPECT_EQ(err.find("terminate called"), std::string::npos) << mode << " at " << mb << " MB";
      EXPECT_EQ(err.find("what():"), std::string::npos) << mode << " at " << mb << " MB";
    }
  }
  EXPECT_GT(ran, 10);
  EXPECT_EQ(aborted, 0);
#endif
}

TEST_F(Cli, NeverOverwritesAnInput) {
  const std::string before = slurp(file("hints.pfm"));
  Result r = vhx("expand --hints hints.pfm --out hints.pfm");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("it is an input"), std::string::npos) << r.err;
  r = vhx("expand --hints hints.pfm --out ./sub/../hints.pfm");
  EXPECT_NE(r.code, 0);
  r = vhx("expand --hints hints.pfm --image left.png --out o.pfm --viz left.png");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(slurp(file("hints.pfm")), before);
}

TEST_F(Cli, OutputsAreWrittenWholeOrNotAtAll) {
  const auto before = listing();
  // The stats cannot be written (no such folder): the map is not written either.
  Result r = vhx("expand --hints hints.pfm --out out.pfm --stats nodir/st.json");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("nodir/st.json"), std::string::npos) << r.err;
  EXPECT_EQ(listing(), before);  // no out.pfm, no temporary file
  // An existing output is replaced only by a complete new one.
  ASSERT_EQ(vhx("expand --hints hints.pfm --out out.pfm").code, 0);
  const std::string first = slurp(file("out.pfm"));
  r = vhx("expand --hints hints.pfm --out out.pfm --radius 1.2 --stats nodir/x.json");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(slurp(file("out.pfm")), first);
}

TEST_F(Cli, CudaBackendWhereThereIsNoneSaysSo) {
  if (vhx::cuda_status().ok()) GTEST_SKIP() << "a GPU is present; covered by the CUDA tests";
  Result r = vhx("expand --hints hints.pfm --out o.pfm --backend cuda");
  EXPECT_EQ(r.code, 1);
  EXPECT_TRUE(r.err.find("not in this build") != std::string::npos ||
              r.err.find("GPU") != std::string::npos)
      << r.err;
  EXPECT_EQ(lines(r.err), 1);
  EXPECT_FALSE(fs::exists(file("o.pfm")));
}

TEST_F(Cli, DemoRunsWithoutFiles) {
  Result r = vhx("demo --out d");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* m : {"sparse", "graph", "linear", "MAE"})
    EXPECT_NE(r.out.find(m), std::string::npos);
  for (const char* f :
       {"demo.png", "left.png", "right.png", "hints.pfm", "graph.pfm", "linear.pfm", "gt.pfm"}) {
    EXPECT_TRUE(fs::exists(file(std::string("d/") + f))) << f;
  }
  // The demo's maps are real: the graph expansion of its hints is its graph map.
  r = vhx("expand --hints d/hints.pfm --image d/left.png --out g.pfm");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(slurp(file("g.pfm")), slurp(file("d/graph.pfm")));
}

TEST_F(Cli, MetricsJson) {
  vhx::HintMap gt(4, 4, 10.f), pred(4, 4);
  pred.at(0, 0) = 10.5f;  // error 0.5
  pred.at(1, 1) = 13.f;   // error 3: bad-2 and bad-3? > 3 is false
  pred.at(2, 2) = 16.f;   // error 6
  gt.at(3, 3) = 0.f;
  pred.at(3, 3) = 5.f;  // not evaluated: no ground truth
  ASSERT_TRUE(vhx::write_hints(file("gt.pfm"), gt.view()).ok());
  ASSERT_TRUE(vhx::write_hints(file("pred.pfm"), pred.view()).ok());
  Result r = vhx("metrics --pred pred.pfm --gt gt.pfm --json");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* key :
       {"\"valid\": 3", "\"mae\": 3.16667", "\"bad2\": 66.6667", "\"bad3\": 33.3333",
        "\"bad4\": 33.3333", "\"bad5\": 33.3333", "\"coverage\": 20", "\"density\": 25"}) {
    EXPECT_NE(r.out.find(key), std::string::npos) << key << " in " << r.out;
  }
}

}  // namespace
