// Hint sources: corners with VIO-like noise, LiDAR-like uniform samples, and
// hint maps from files.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "eval/random.h"
#include "vhx/eval.h"

namespace vhx {
namespace eval {

namespace {

bool valid(float v) { return v > 0.f && std::isfinite(v); }

// gt + noise, kept positive.
float noisy(float gt, const NoiseModel& noise, Rng& rng) {
  double e;
  if (noise.outliers > 0.f && rng.uniform() < noise.outliers) {
    const double mag = 3.0 + 17.0 * rng.uniform();
    e = rng.uniform() < 0.5 ? -mag : mag;
  } else {
    e = noise.sigma > 0.f ? noise.sigma * rng.normal() : 0.0;
  }
  return static_cast<float>(std::max(0.25, static_cast<double>(gt) + e));
}

cv::Mat grey_of(const Image& img) {
  const int type = CV_MAKETYPE(CV_8U, img.channels());
  const cv::Mat m(img.rows(), img.cols(), type, const_cast<std::uint8_t*>(img.data()));
  cv::Mat grey;
  if (img.channels() == 1) {
    grey = m.clone();
  } else if (img.channels() == 3) {
    cv::cvtColor(m, grey, cv::COLOR_BGR2GRAY);
  } else {
    cv::cvtColor(m, grey, cv::COLOR_BGRA2GRAY);
  }
  return grey;
}

class KeypointSource : public HintSource {
 public:
  explicit KeypointSource(const KeypointOptions& o) : o_(o) {}
  std::string name() const override { return "keypoints"; }
  Status make(const LoadedScene& s, std::uint64_t seed, HintMap* hints) const override {
    if (s.left.empty()) return Status(Code::kInvalidArgument, s.scene.name + ": no left image");
    if (o_.count < 1) return Status(Code::kInvalidArgument, "keypoint count must be >= 1");
    // Every corner, strongest first (maxCorners = 0: no limit); the first
    // `count` that land on valid ground truth become hints, so sparse ground
    // truth (KITTI's LiDAR) still gives `count` hints where it can.
    std::vector<cv::Point2f> corners;
    try {
      cv::goodFeaturesToTrack(grey_of(s.left), corners, 0, o_.quality, o_.min_distance);
    } catch (const cv::Exception& e) {
      return Status(Code::kInternal, std::string("corner detection failed: ") + e.what());
    }
    HintMap h(s.gt.rows(), s.gt.cols());
    Rng rng(seed);
    int taken = 0;
    for (const cv::Point2f& p : corners) {
      if (taken == o_.count) break;
      const int r = std::clamp(static_cast<int>(std::lround(p.y)), 0, h.rows() - 1);
      const int c = std::clamp(static_cast<int>(std::lround(p.x)), 0, h.cols() - 1);
      const float g = s.gt.at(r, c);
      if (!valid(g) || h.at(r, c) > 0.f) continue;
      h.at(r, c) = noisy(g, o_.noise, rng);
      ++taken;
    }
    *hints = std::move(h);
    return Status::Ok();
  }

 private:
  KeypointOptions o_;
};

class LidarSource : public HintSource {
 public:
  explicit LidarSource(const LidarOptions& o) : o_(o) {}
  std::string name() const override { return "lidar"; }
  Status make(const LoadedScene& s, std::uint64_t seed, HintMap* hints) const override {
    if (!(o_.density > 0.0) || o_.density > 1.0) {
      return Status(Code::kInvalidArgument,
                    "LiDAR density must be in (0, 1] (got " + std::to_string(o_.density) + ")");
    }
    std::vector<std::uint32_t> valid_px;
    for (int r = 0; r < s.gt.rows(); ++r) {
      for (int c = 0; c < s.gt.cols(); ++c) {
        if (valid(s.gt.at(r, c)))
          valid_px.push_back(static_cast<std::uint32_t>(r * s.gt.cols() + c));
      }
    }
    const std::size_t want = static_cast<std::size_t>(
        std::llround(o_.density * static_cast<double>(s.gt.rows()) * s.gt.cols()));
    const std::size_t n = std::min(want, valid_px.size());
    Rng rng(seed);
    for (std::size_t k = 0; k < n; ++k) {  // partial Fisher-Yates
      const std::size_t j = k + static_cast<std::size_t>(rng.below(valid_px.size() - k));
      std::swap(valid_px[k], valid_px[j]);
    }
    HintMap h(s.gt.rows(), s.gt.cols());
    std::sort(valid_px.begin(), valid_px.begin() + static_cast<std::ptrdiff_t>(n));
    for (std::size_t k = 0; k < n; ++k) {
      const int r = static_cast<int>(valid_px[k] / s.gt.cols()),
                c = static_cast<int>(valid_px[k] % s.gt.cols());
      h.at(r, c) = o_.noise.sigma > 0.f || o_.noise.outliers > 0.f
                       ? noisy(s.gt.at(r, c), o_.noise, rng)
                       : s.gt.at(r, c);
    }
    *hints = std::move(h);
    return Status::Ok();
  }

 private:
  LidarOptions o_;
};

class FileSource : public HintSource {
 public:
  explicit FileSource(std::string dir) : dir_(std::move(dir)) {}
  std::string name() const override { return "file"; }
  Status make(const LoadedScene& s, std::uint64_t, HintMap* hints) const override {
    std::string flat = s.scene.name;
    std::replace(flat.begin(), flat.end(), '/', '_');
    std::vector<std::string> tried;
    for (const std::string& stem : {s.scene.name, flat}) {
      for (const char* ext : {".npy", ".pfm", ".png", ".csv"}) {
        const std::string path = dir_ + "/" + stem + ext;
        tried.push_back(path);
        std::error_code ec;
        if (!std::filesystem::exists(path, ec)) continue;
        HintReadOptions o;
        o.rows = s.gt.rows();
        o.cols = s.gt.cols();
        HintMap h;
        Status st = read_hints(path, &h, o);
        if (!st.ok()) return st;
        if (h.rows() != s.gt.rows() || h.cols() != s.gt.cols()) {
          return Status(Code::kInvalidArgument,
                        path + ": the hints are " + std::to_string(h.cols()) + "x" +
                            std::to_string(h.rows()) + " but the scene is " +
                            std::to_string(s.gt.cols()) + "x" + std::to_string(s.gt.rows()));
        }
        *hints = std::move(h);
        return Status::Ok();
      }
    }
    return Status(Code::kIoError, "no hint file for scene " + s.scene.name + " (looked for " +
                                      tried.front() + " and " + std::to_string(tried.size() - 1) +
                                      " other names)");
  }

 private:
  std::string dir_;
};

}  // namespace

std::unique_ptr<HintSource> keypoint_hints(const KeypointOptions& o) {
  return std::make_unique<KeypointSource>(o);
}
std::unique_ptr<HintSource> lidar_hints(const LidarOptions& o) {
  return std::make_unique<LidarSource>(o);
}
std::unique_ptr<HintSource> file_hints(const std::string& dir) {
  return std::make_unique<FileSource>(dir);
}

std::string hint_file_for(const std::string& dir, const std::string& scene,
                          const std::string& ext) {
  return dir + "/" + scene + ext;
}

}  // namespace eval
}  // namespace vhx
