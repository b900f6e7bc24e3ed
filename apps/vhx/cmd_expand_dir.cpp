// vhx expand --hints-dir IN --out-dir OUT: a whole data set. Files are read
// and decoded on worker threads, expanded on all CPU cores or in GPU batches
// of frames of one size, written atomically; outputs already complete are
// skipped (so a stopped run resumes), a progress line shows frames/s and the
// ETA, and a file that fails is reported without stopping the rest.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include "apps/vhx/commands.h"
#include "core/detail/oom_status.h"
#include "vhx/backend.h"
#include "vhx/io.h"

namespace fs = std::filesystem;

namespace vhx_cli {

using vhx::Status;

namespace {

struct Job {
  fs::path in, out, image;  // image: empty when there is none
};

// A batch buffer of whole pages of its own (page-aligned, its size rounded
// up to pages), on the GPU pinned for as long as it lives so that the CUDA
// backend copies it straight to and from the GPU without its staging copy.
// The driver page-locks whole pages; a buffer that shares no page with
// another never depends on how it treats two registrations that meet on one
// page (it accepts them, as far as public reports go; pages of their own
// cost nothing to be sure). Where pinning fails the buffer works as before,
// staged. It grows only (a smaller batch uses its start).
class BatchBuffer {
 public:
  // Throws std::bad_alloc (the caller's guard turns it into a Status).
  void reserve(std::size_t bytes, bool pin) {
    if (mem_ && bytes <= bytes_) return;
    pin_.reset();  // unpinned before it is freed
    mem_.reset();
    bytes_ = 0;
    const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
    // At least a page: a batch of maps of no pixel still has an address.
    const std::size_t size = std::max(page, (bytes + page - 1) / page * page);
    void* p = std::aligned_alloc(page, size);
    if (p == nullptr) throw std::bad_alloc();
    mem_.reset(p);
    bytes_ = size;
    if (pin) (void)pin_.pin(p, size);  // an optimisation: its failure is harmless
  }
  template <class T>
  T* as() const {
    return static_cast<T*>(mem_.get());
  }

 private:
  struct Free {
    void operator()(void* p) const { std::free(p); }
  };
  std::unique_ptr<void, Free> mem_;  // declared first: destroyed after the pin
  vhx::PinnedHostMemory pin_;
  std::size_t bytes_ = 0;
};

struct Loaded {
  std::size_t job = 0;
  vhx::HintMap hints;
  vhx::Image image;
  Status status;
};

bool is_hint_file(const fs::path& p) {
  const vhx::HintFormat f = vhx::format_from_path(p.string());
  return f != vhx::HintFormat::kAuto;
}

fs::path image_for(const fs::path& dir, const fs::path& rel) {
  if (dir.empty()) return {};
  for (const char* ext : {".png", ".jpg", ".jpeg", ".ppm", ".pgm"}) {
    fs::path p = dir / rel;
    p.replace_extension(ext);
    if (fs::exists(p)) return p;
  }
  return {};
}

class Progress {
 public:
  Progress(std::size_t total, bool show) : total_(total), show_(show), t0_(now()) {}
  // Never throws: it runs while the workers do, which must be joined
  // before anything leaves expand_dir (a line it cannot build is skipped).
  void tick(std::size_t done, std::size_t failed) noexcept {
    try {
      draw(done, failed);
    } catch (...) {
    }
  }
  void finish() {
    if (show_) std::fprintf(stderr, "\r\033[K");
  }
  double seconds() const { return now() - t0_; }

 private:
  void draw(std::size_t done, std::size_t failed) {
    if (!show_) return;
    const double t = now() - t0_;
    if (done < total_ && t - last_ < 0.2) return;
    last_ = t;
    const double rate = t > 0 ? done / t : 0;
    const double eta = rate > 0 ? (total_ - done) / rate : 0;
    const int width = 30;
    const int fill = total_ ? static_cast<int>(width * done / total_) : width;
    std::fprintf(stderr, "\r\033[K[%s%s] %zu/%zu  %.1f frames/s  ETA %dm%02ds%s",
                 std::string(fill, '#').c_str(), std::string(width - fill, '.').c_str(), done,
                 total_, rate, static_cast<int>(eta) / 60, static_cast<int>(eta) % 60,
                 failed ? ("  " + std::to_string(failed) + " failed").c_str() : "");
    std::fflush(stderr);
  }
  static double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  std::size_t total_;
  bool show_;
  double t0_, last_ = -1;
};

// Where a data-set run's time goes, summed over the threads that spend it:
// reading and decoding, copying into the batch buffers (the batched path's
// readers), expanding, encoding and writing (thread seconds); and, in the
// batched (GPU) path, what its expanding threads did: the expansion calls
// (for the GPU: the copies to and from it and the kernels), waiting for
// filled batches and waiting for room among the writers. Which of these
// fills the expanding threads' time says what bounds the run.
class TimeAccount {
 public:
  enum Part { kRead, kExpand, kWrite, kStage, kWaitRead, kWaitWrite, kParts };
  template <class F>
  auto time(Part p, F&& f) -> decltype(f()) {
    const auto t0 = std::chrono::steady_clock::now();
    struct Add {
      std::atomic<long long>& to;
      std::chrono::steady_clock::time_point t0;
      ~Add() {
        to += std::chrono::duration_cast<std::chrono::nanoseconds>(
                  std::chrono::steady_clock::now() - t0)
                  .count();
      }
    } add{ns_[p], t0};
    return f();
  }
  double seconds(Part p) const { return static_cast<double>(ns_[p].load()) * 1e-9; }
  // "reading 4.10 ms a frame, expanding 0.31, writing 1.52 (thread time)" and,
  // for the batched path, its copies and what its expanding threads did.
  std::string summary(std::size_t frames, bool batched) const {
    if (frames == 0) return "";
    const double n = static_cast<double>(frames);
    char buf[320];
    if (batched) {
      std::snprintf(buf, sizeof buf,
                    "reading %.2f ms a frame, copying into batches %.2f, expanding %.2f, "
                    "writing %.2f (thread time)",
                    1e3 * seconds(kRead) / n, 1e3 * seconds(kStage) / n, 1e3 * seconds(kExpand) / n,
                    1e3 * seconds(kWrite) / n);
    } else {
      std::snprintf(
          buf, sizeof buf, "reading %.2f ms a frame, expanding %.2f, writing %.2f (thread time)",
          1e3 * seconds(kRead) / n, 1e3 * seconds(kExpand) / n, 1e3 * seconds(kWrite) / n);
    }
    std::string out = buf;
    if (batched) {
      const double busy = seconds(kExpand) + seconds(kWaitRead) + seconds(kWaitWrite);
      if (busy > 0) {
        std::snprintf(buf, sizeof buf,
                      "; the expanding threads: %.0f%% expanding, %.0f%% waiting for filled "
                      "batches, %.0f%% waiting for the writers",
                      100 * seconds(kExpand) / busy, 100 * seconds(kWaitRead) / busy,
                      100 * seconds(kWaitWrite) / busy);
        out += buf;
      }
    }
    return out;
  }

 private:
  std::atomic<long long> ns_[kParts] = {};
};

// Starts up to n threads running f(t), t = 0 .. n-1, into *to; returns how
// many started. A thread the system cannot start (std::system_error for
// EAGAIN, or no memory) ends the starting without an exception: the run goes
// on with the threads it has, and a caller with none of a kind it needs stops.
template <class F>
int start_threads(std::vector<std::thread>* to, int n, F f) {
  int started = 0;
  try {
    to->reserve(static_cast<std::size_t>(n));
    for (; started < n; ++started) to->emplace_back(f, started);
  } catch (...) {
  }
  return started;
}

void join_all(std::vector<std::thread>* threads) {
  for (std::thread& t : *threads) t.join();
}

}  // namespace

int expand_dir(const Args& a, const std::string& method, const vhx::GraphOptions& gopt,
               const vhx::LinearOptions& lopt, vhx::Backend backend) {
  const fs::path in_dir = a.get("hints-dir"), out_dir = a.get("out-dir");
  const fs::path img_dir = a.get("images-dir");
  const std::string fmt = a.get("format", "pfm");
  if (fmt != "pfm" && fmt != "npy" && fmt != "png") {
    return fail("expand", "--format: '" + fmt + "' is not pfm, npy or png", kExitUsage);
  }
  long long jobs_n = 0, batch = 0;
  Status s =
      a.get_int("jobs", static_cast<long long>(std::max(1u, std::thread::hardware_concurrency())),
                1, 256, &jobs_n);
  // 8 frames a batch by default: on the H100 machine (16 cores) it ran
  // 12,000 KITTI VIO frames at 4,755-5,417 frames/s where 32 ran 4,586-4,670
  // (4: 3,360-4,854, 16: 3,895-4,393) and 3,000 LiDAR frames at 2,447-2,451
  // (32: 1,420-1,442; bench/README.md, twenty-sixth session).
  if (s.ok()) s = a.get_int("batch", 8, 1, 4096, &batch);
  if (!s.ok()) return fail("expand", s.message(), kExitUsage);
  if (backend == vhx::Backend::kCuda) {  // say it once, not once per file
    const Status gpu = vhx::cuda_status();
    if (!gpu.ok()) return fail("expand", "--backend cuda: " + gpu.message());
  }
  std::error_code ec;
  if (!fs::is_directory(in_dir, ec)) {
    return fail("expand", "--hints-dir " + in_dir.string() + ": not a folder");
  }
  if (fs::weakly_canonical(in_dir, ec) == fs::weakly_canonical(out_dir, ec)) {
    return fail("expand", "--out-dir must not be the --hints-dir (inputs are never overwritten)",
                kExitUsage);
  }
  // The work: every hint file, its output, and its image.
  std::vector<Job> all;
  for (auto it = fs::recursive_directory_iterator(in_dir, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (!it->is_regular_file() || !is_hint_file(it->path())) continue;
    const fs::path rel = fs::relative(it->path(), in_dir);
    Job j;
    j.in = it->path();
    j.out = out_dir / rel;
    j.out.replace_extension("." + fmt);
    j.image = image_for(img_dir, rel);
    all.push_back(std::move(j));
  }
  if (ec) return fail("expand", in_dir.string() + ": " + ec.message());
  std::sort(all.begin(), all.end(), [](const Job& x, const Job& y) { return x.in < y.in; });
  std::vector<Job> jobs;
  std::size_t skipped = 0;
  for (Job& j : all) {
    // Written atomically: present means complete, unless empty (what a power
    // loss can leave of a file written with --no-fsync).
    std::error_code se;
    const auto size = fs::file_size(j.out, se);
    if (!se && size > 0) {
      ++skipped;
    } else {
      jobs.push_back(std::move(j));
    }
  }
  const vhx::HintFormat out_format = vhx::format_from_path(("x." + fmt));
  vhx::WriteOptions wopt;
  wopt.sync = !a.has("no-fsync");
  const bool show = ::isatty(2) != 0 || a.has("progress");
  Progress progress(jobs.size(), show);
  std::atomic<std::size_t> done{0}, failed{0};
  TimeAccount spent;
  std::mutex log_mu;
  auto report = [&](const Job& j, const Status& st) {
    ++failed;
    std::lock_guard<std::mutex> lk(log_mu);
    if (show) std::fprintf(stderr, "\r\033[K");
    // No allocation here (it runs on the workers, also when memory ran out).
    const char* m = st.message().c_str();
    if (std::strstr(m, j.in.c_str()) != nullptr) {  // the message names the file already
      std::fprintf(stderr, "vhx expand: %s\n", m);
    } else {
      std::fprintf(stderr, "vhx expand: %s: %s\n", j.in.c_str(), m);
    }
  };
  // Everything a worker does per file turns an exception (out of memory) into
  // that file's error: an exception leaving a worker thread would end the
  // process, and in GPU mode a producer that died would leave the consumer
  // waiting for its file.
  auto guarded = [](auto&& f) -> Status {
    try {
      return f();
    } catch (const std::bad_alloc&) {
      // (Short enough for the string's own storage: no allocation.)
      return Status(vhx::Code::kOutOfMemory, "out of memory");
    } catch (const std::exception& e) {
      return vhx::detail::status_without_memory(
          vhx::Code::kInternal, [&] { return Status(vhx::Code::kInternal, e.what()); });
    }
  };
  auto load = [&](std::size_t k) {
    Loaded l;
    l.job = k;
    const Job& j = jobs[k];
    l.status = spent.time(TimeAccount::kRead, [&] {
      return guarded([&]() -> Status {
        if (!j.image.empty()) {
          Status st = vhx::read_image(j.image.string(), &l.image);
          if (!st.ok()) return st;
        }
        vhx::HintReadOptions ro;
        if (!l.image.empty()) {
          ro.rows = l.image.rows();
          ro.cols = l.image.cols();
        }
        Status st = vhx::read_hints(j.in.string(), &l.hints, ro);
        if (st.ok() && !l.image.empty() &&
            (l.image.rows() != l.hints.rows() || l.image.cols() != l.hints.cols())) {
          st = Status(vhx::Code::kFormatError, "size mismatch with the image " + j.image.string());
        }
        return st;
      });
    });
    if (!l.status.ok()) {
      l.hints = vhx::HintMap();
      l.image = vhx::Image();
    }
    return l;
  };
  auto write = [&](const Job& j, vhx::ConstHintMapView m) {
    const Status st = spent.time(TimeAccount::kWrite, [&] {
      return guarded([&]() -> Status {
        std::error_code e2;
        fs::create_directories(j.out.parent_path(), e2);
        if (e2)
          return Status(vhx::Code::kIoError, j.out.parent_path().string() + ": " + e2.message());
        return vhx::write_hints(j.out.string(), m, out_format, wopt);
      });
    });
    if (!st.ok()) report(j, st);
    ++done;
  };
  // The per-file path runs on the CPU only; `ws` is its worker's graph
  // buffers, kept from file to file.
  auto expand_one = [&](Loaded& l, vhx::HintMap* out, vhx::CpuWorkspace& ws) {
    return spent.time(TimeAccount::kExpand, [&] {
      return guarded([&]() -> Status {
        // The worker's output map serves every file of its shape: the
        // expansions write every pixel, whatever the map held.
        if (out->rows() != l.hints.rows() || out->cols() != l.hints.cols())
          *out = vhx::HintMap(l.hints.rows(), l.hints.cols());
        const vhx::ImageView iv = l.image.view();
        return method == "graph"
                   ? vhx::graph_expand(ws, l.hints.view(), l.image.empty() ? nullptr : &iv,
                                       out->view(), gopt, nullptr)
                   : vhx::linear_expand(l.hints.view(), out->view(), lopt, nullptr,
                                        vhx::Backend::kCpu);
      });
    });
  };

  const bool batched = !(backend == vhx::Backend::kCpu && !a.has("batch"));
  if (!batched) {
    // All cores: each worker reads, expands and writes its files.
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> pool;
    const int workers = start_threads(&pool, static_cast<int>(jobs_n), [&](int) {
      vhx::CpuWorkspace ws;
      vhx::HintMap out;
      for (std::size_t k; (k = next++) < jobs.size();) {
        Loaded l = load(k);
        if (l.status.ok()) l.status = expand_one(l, &out, ws);
        if (!l.status.ok()) {
          report(jobs[k], l.status);
          ++done;
          continue;
        }
        write(jobs[k], out.view());
      }
    });
    if (workers == 0) return fail("expand", "could not start a worker thread (out of memory?)");
    while (done < jobs.size()) {
      progress.tick(done, failed);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    join_all(&pool);
  } else {
    // GPU (or --batch). The readers decode each file and copy it into a slot
    // of the open batch of its shape (one size, one kind of image), on their
    // own threads; `kExpanders` threads each take a batch whose slots are
    // filled and expand it in one call, so while one batch is expanded (on
    // the GPU: copied in, expanded and copied out, on that thread's stream)
    // the next is filled and another may be in flight. Writers, on threads of
    // their own, encode and write the frames. No thread copies every frame:
    // the one batching thread that did bounded the CUDA backend at about
    // 1,000 KITTI frames/s (twenty-second session, H200).
    constexpr int kExpanders = 2;
    // Batch buffers live across batches: a fresh 100 MB allocation per batch
    // costs its page faults and zero-fill, which would bound the GPU. On the
    // GPU every batch buffer is pinned for as long as it lives, so the CUDA
    // backend copies it straight to and from the GPU, without its own
    // staging copy (where pinning fails, the buffers work as before, staged).
    const bool pin = backend == vhx::Backend::kCuda;
    struct Batch {
      int rows = 0, cols = 0, ch = 0;  // the shape; ch 0: no image
      int cap = 0, claimed = 0, filled = 0;
      std::vector<std::size_t> jobs;  // by slot
      BatchBuffer in, img;
    };
    // One batch filling, one filled and waiting, one a expanding thread.
    std::vector<std::unique_ptr<Batch>> batches;
    for (int b = 0; b < kExpanders + 2; ++b) batches.push_back(std::make_unique<Batch>());
    std::mutex mu;
    std::condition_variable cv;  // a batch freed, filled or closed; the readers done
    std::vector<Batch*> free_batches;
    for (auto& b : batches) free_batches.push_back(b.get());
    // Closed batches (no more slots given out), oldest first. Both lists
    // hold at most the four batches and have room for them from the start:
    // moving a batch between them never allocates (close_open runs where
    // an exception would end the process).
    std::vector<Batch*> ready;
    ready.reserve(batches.size());
    Batch* open = nullptr;  // slots given out to readers of its shape
    int readers_left = static_cast<int>(jobs_n);
    auto close_open = [&] {  // with mu held
      if (open == nullptr) return;
      if (open->claimed > 0) {
        ready.push_back(open);
      } else {
        free_batches.push_back(open);
      }
      open = nullptr;
      cv.notify_all();
    };
    std::atomic<std::size_t> next{0};
    auto reader = [&](int) {
      for (std::size_t k; (k = next++) < jobs.size();) {
        Loaded l = load(k);
        if (!l.status.ok()) {
          report(jobs[k], l.status);
          ++done;
          continue;
        }
        const int rows = l.hints.rows(), cols = l.hints.cols();
        const int ch = l.image.empty() ? 0 : l.image.channels();
        const std::size_t plane = static_cast<std::size_t>(rows) * cols;
        Batch* b = nullptr;
        int slot = 0;
        Status st = guarded([&]() -> Status {
          std::unique_lock<std::mutex> lk(mu);
          while (open == nullptr || open->rows != rows || open->cols != cols || open->ch != ch ||
                 open->claimed == open->cap) {
            close_open();
            cv.wait(lk, [&] { return !free_batches.empty(); });
            if (open != nullptr) continue;  // another reader opened one meanwhile
            Batch* f = free_batches.back();
            free_batches.pop_back();
            // At most kMaxMapPixels pixels a batch (what one file may hold,
            // so rows * frames fits an int). Maps of no pixel, which the
            // readers accept, hold no byte: any count fits.
            const std::size_t per_call = static_cast<std::size_t>(
                plane == 0 ? static_cast<std::uint64_t>(batch) : vhx::kMaxMapPixels / plane);
            f->rows = rows;
            f->cols = cols;
            f->ch = ch;
            f->cap = static_cast<int>(std::max<std::size_t>(
                1, std::min<std::size_t>(static_cast<std::size_t>(batch), per_call)));
            f->claimed = f->filled = 0;
            try {
              f->jobs.resize(static_cast<std::size_t>(f->cap));
              f->in.reserve(plane * f->cap * sizeof(float), pin);
              if (ch) f->img.reserve(plane * f->cap * ch, pin);
            } catch (...) {
              free_batches.push_back(f);
              cv.notify_all();
              throw;
            }
            open = f;
          }
          b = open;
          slot = b->claimed++;
          b->jobs[static_cast<std::size_t>(slot)] = k;
          return Status::Ok();
        });
        if (!st.ok()) {
          report(jobs[k], st);
          ++done;
          continue;
        }
        spent.time(TimeAccount::kStage, [&] {
          std::copy(l.hints.values().begin(), l.hints.values().end(),
                    b->in.as<float>() + plane * slot);
          if (ch)
            std::copy(l.image.data(), l.image.data() + plane * ch,
                      b->img.as<std::uint8_t>() + plane * ch * slot);
        });
        std::lock_guard<std::mutex> lk(mu);
        ++b->filled;
        cv.notify_all();
      }
      std::lock_guard<std::mutex> lk(mu);
      if (--readers_left == 0) close_open();
      cv.notify_all();
    };
    // Writers: encoding and writing a frame takes longer than its share of a
    // GPU batch, so they run on threads of their own.
    struct Write {
      std::size_t job;
      std::shared_ptr<const void> batch;  // keeps the batch's output alive
      vhx::ConstHintMapView frame;
    };
    std::mutex wmu;
    std::condition_variable wcv;
    std::deque<Write> writes;
    const std::size_t write_cap = static_cast<std::size_t>(4 * batch);
    bool closed = false;
    auto writer = [&](int) {
      for (;;) {
        Write w;
        {
          std::unique_lock<std::mutex> lk(wmu);
          wcv.wait(lk, [&] { return closed || !writes.empty(); });
          if (writes.empty()) return;
          w = std::move(writes.front());
          writes.pop_front();
          wcv.notify_all();
        }
        write(jobs[w.job], w.frame);
      }
    };
    // Outputs, which writers hold, return to a pool when the last frame of
    // their batch is written.
    std::mutex pool_mu;
    std::vector<std::unique_ptr<BatchBuffer>> out_pool;
    constexpr std::size_t kPoolMax = 64;  // batches in flight stay far fewer
    out_pool.reserve(kPoolMax);           // so the deleter's push_back never allocates
    auto take_out = [&](std::size_t bytes) {
      std::unique_ptr<BatchBuffer> m;
      {
        std::lock_guard<std::mutex> lk(pool_mu);
        if (!out_pool.empty()) {
          m = std::move(out_pool.back());
          out_pool.pop_back();
        }
      }
      if (!m) m = std::make_unique<BatchBuffer>();
      m->reserve(bytes, pin);
      return std::shared_ptr<BatchBuffer>(m.release(), [&](BatchBuffer* p) {
        std::unique_ptr<BatchBuffer> back(p);
        std::lock_guard<std::mutex> lk(pool_mu);
        if (out_pool.size() < kPoolMax) out_pool.push_back(std::move(back));
      });
    };
    // An expanding thread's one allocation, made before the threads start.
    std::vector<std::vector<std::size_t>> ran_by(kExpanders);
    for (auto& r : ran_by) r.reserve(static_cast<std::size_t>(batch));
    auto expander = [&](int e) {
      std::vector<std::size_t>& ran = ran_by[static_cast<std::size_t>(e)];
      for (;;) {
        Batch* b = nullptr;
        {
          std::unique_lock<std::mutex> lk(mu);
          // The first closed batch once its copies are in; or, while idle, the
          // open batch's filled frames (the batch size adapts to the readers'
          // pace); none left once the readers are done.
          auto pick = [&]() -> bool {
            if (!ready.empty()) {
              if (ready.front()->filled < ready.front()->claimed) return false;
              b = ready.front();
              ready.erase(ready.begin());
              return true;
            }
            if (open != nullptr && open->filled > 0 && open->filled == open->claimed) {
              b = open;
              open = nullptr;
              return true;
            }
            return readers_left == 0 && open == nullptr;
          };
          spent.time(TimeAccount::kWaitRead, [&] { cv.wait(lk, pick); });
          if (b == nullptr) {
            cv.notify_all();
            return;
          }
          cv.notify_all();
        }
        const int rows = b->rows, cols = b->cols, ch = b->ch, n = b->filled;
        const std::size_t plane = static_cast<std::size_t>(rows) * cols;
        std::shared_ptr<BatchBuffer> out;
        Status st = guarded([&]() -> Status {
          out = take_out(plane * b->cap * sizeof(float));
          const std::size_t pitch = static_cast<std::size_t>(cols) * sizeof(float);
          const vhx::HintMapView iv{b->in.as<float>(), rows, cols, pitch, n};
          const vhx::HintMapView ov{out->as<float>(), rows, cols, pitch, n};
          const vhx::ImageView im{
              ch ? b->img.as<std::uint8_t>() : nullptr,       rows, cols, ch ? ch : 1,
              static_cast<std::size_t>(cols) * (ch ? ch : 1), n};
          return spent.time(TimeAccount::kExpand, [&] {
            return method == "graph"
                       ? vhx::graph_expand(iv, ch ? &im : nullptr, ov, gopt, nullptr, backend)
                       : vhx::linear_expand(iv, ov, lopt, nullptr, backend);
          });
        });
        // Its jobs leave with it (room for `batch` reserved up front: no
        // allocation here); its inputs are free again.
        ran.assign(b->jobs.begin(), b->jobs.begin() + n);
        {
          std::lock_guard<std::mutex> lk(mu);
          free_batches.push_back(b);
          cv.notify_all();
        }
        // The writers take the frames; the batch's output lives until its
        // last frame is written. A frame the queue had no memory for fails
        // with the rest of its batch's, as a failed expansion's frames do.
        int queued = 0;
        if (st.ok()) {
          st = guarded([&]() -> Status {
            const vhx::ConstHintMapView ov{out->as<float>(), rows, cols,
                                           static_cast<std::size_t>(cols) * sizeof(float), n};
            std::unique_lock<std::mutex> lk(wmu);
            spent.time(TimeAccount::kWaitWrite,
                       [&] { wcv.wait(lk, [&] { return writes.size() < write_cap; }); });
            for (; queued < n; ++queued) {
              writes.push_back(Write{ran[static_cast<std::size_t>(queued)], out, ov.frame(queued)});
            }
            wcv.notify_all();
            return Status::Ok();
          });
        }
        for (int f = queued; f < n; ++f) {
          report(jobs[ran[static_cast<std::size_t>(f)]], st);
          ++done;
        }
      }
    };
    // Started writers first, then the expanding threads, then the readers,
    // so that a kind that cannot start at all stops the run before anything
    // waits on it; fewer threads of a kind than asked for only slow it.
    auto close_writers = [&] {
      {
        std::lock_guard<std::mutex> lk(wmu);
        closed = true;
      }
      wcv.notify_all();
    };
    std::vector<std::thread> writers, expanders, pool;
    if (start_threads(&writers, static_cast<int>(jobs_n), writer) == 0)
      return fail("expand", "could not start a writer thread (out of memory?)");
    if (start_threads(&expanders, kExpanders, expander) == 0) {
      close_writers();
      join_all(&writers);
      return fail("expand", "could not start an expanding thread (out of memory?)");
    }
    const int readers = start_threads(&pool, static_cast<int>(jobs_n), reader);
    {
      // Readers that never started never finish: they are done now.
      std::lock_guard<std::mutex> lk(mu);
      readers_left -= static_cast<int>(jobs_n) - readers;
      if (readers_left == 0) close_open();
      cv.notify_all();
    }
    if (readers == 0) {
      join_all(&expanders);
      close_writers();
      join_all(&writers);
      return fail("expand", "could not start a reader thread (out of memory?)");
    }
    while (done < jobs.size()) {
      progress.tick(done, failed);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    join_all(&pool);
    join_all(&expanders);
    close_writers();
    join_all(&writers);
  }
  progress.tick(done, failed);
  progress.finish();
  const double sec = progress.seconds();
  // Where the time went, before the summary (which stays the last line).
  const std::string where = spent.summary(jobs.size(), batched);
  if (!where.empty()) std::printf("vhx expand: %s\n", where.c_str());
  std::printf(
      "vhx expand: %zu file(s) expanded (%s, %s), %zu already done and skipped, %zu "
      "failed; %.1f frames/s over %.1f s -> %s\n",
      jobs.size() - failed, method.c_str(), vhx::backend_name(backend), skipped,
      static_cast<std::size_t>(failed), sec > 0 ? (jobs.size() - failed) / sec : 0.0, sec,
      out_dir.string().c_str());
  return failed > 0 ? 1 : 0;
}

}  // namespace vhx_cli
