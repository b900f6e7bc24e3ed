// The evaluation of the paper's Table 1: hints, density and error before and
// after each expansion, per scene and averaged.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "io/json.h"
#include "vhx/eval.h"

namespace vhx {
namespace eval {

namespace {

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : s) {
    h ^= ch;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace

const char* method_name(Method m) {
  switch (m) {
    case Method::kSparse:
      return "sparse";
    case Method::kGraph:
      return "graph";
    case Method::kLinear:
      return "linear";
  }
  return "unknown";
}

Status parse_methods(const std::string& text, std::vector<Method>* out) {
  std::vector<Method> ms;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item == "sparse") {
      ms.push_back(Method::kSparse);
    } else if (item == "graph") {
      ms.push_back(Method::kGraph);
    } else if (item == "linear") {
      ms.push_back(Method::kLinear);
    } else {
      return Status(
          Code::kInvalidArgument,
          "unknown method '" + item + "' (use sparse, graph and linear, comma-separated)");
    }
  }
  if (ms.empty()) return Status(Code::kInvalidArgument, "no methods given");
  *out = ms;
  return Status::Ok();
}

Status evaluate_scene(const LoadedScene& scene, const HintSource& source,
                      const EvalOptions& options, SceneResult* out) {
  SceneResult res;
  res.scene = scene.scene.name;
  res.rows = scene.gt.rows();
  res.cols = scene.gt.cols();
  HintMap hints;
  Status s = source.make(scene, options.seed ^ fnv1a(scene.scene.name), &hints);
  if (!s.ok()) return s;
  const ImageView left = scene.left.view();
  const Image* mask = scene.mask.empty() ? nullptr : &scene.mask;
  for (Method m : options.methods) {
    MethodResult mr;
    mr.method = m;
    if (m == Method::kSparse) {
      mr.map = hints;
      std::uint64_t n = 0;
      for (float v : hints.values()) n += v > 0.f && std::isfinite(v);
      mr.stats.nodes = n;
    } else {
      mr.map = HintMap(hints.rows(), hints.cols());
      const auto t0 = std::chrono::steady_clock::now();
      if (m == Method::kGraph) {
        s = graph_expand(hints.view(), options.use_image ? &left : nullptr, mr.map.view(),
                         options.graph, &mr.stats, options.backend);
      } else {
        s = linear_expand(hints.view(), mr.map.view(), options.linear, &mr.stats, options.backend);
      }
      mr.expand_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (!s.ok())
        return Status(s.code(), std::string(method_name(m)) + " expansion: " + s.message(),
                      s.needed());
    }
    s = compute_metrics(mr.map.view(), scene.gt.view(), mask, &mr.metrics);
    if (!s.ok()) return s;
    res.methods.push_back(std::move(mr));
  }
  res.ok = true;
  *out = std::move(res);
  return Status::Ok();
}

std::vector<MethodSummary> summarize(const std::vector<SceneResult>& results,
                                     const std::vector<Method>& methods) {
  std::vector<MethodSummary> out;
  for (Method m : methods) {
    MethodSummary s;
    s.method = m;
    for (const SceneResult& r : results) {
      if (!r.ok) continue;
      for (const MethodResult& mr : r.methods) {
        if (mr.method != m) continue;
        ++s.scenes;
        s.hints += static_cast<double>(mr.metrics.pred_valid);
        s.density += mr.metrics.density;
        s.coverage += mr.metrics.coverage;
        s.expand_ms += mr.expand_ms;
        // A map with no evaluated pixel has no error: count it as 0 in no mean.
        if (mr.metrics.valid > 0) {
          s.mae += mr.metrics.mae;
          s.bad2 += mr.metrics.bad2;
          s.bad3 += mr.metrics.bad3;
          s.bad4 += mr.metrics.bad4;
          s.bad5 += mr.metrics.bad5;
        }
      }
    }
    if (s.scenes > 0) {
      int with_error = 0;
      for (const SceneResult& r : results) {
        if (!r.ok) continue;
        for (const MethodResult& mr : r.methods)
          with_error += mr.method == m && mr.metrics.valid > 0;
      }
      const double n = s.scenes, ne = std::max(1, with_error);
      s.hints /= n;
      s.density /= n;
      s.coverage /= n;
      s.expand_ms /= n;
      s.mae /= ne;
      s.bad2 /= ne;
      s.bad3 /= ne;
      s.bad4 /= ne;
      s.bad5 /= ne;
      if (with_error == 0) s.mae = s.bad2 = s.bad3 = s.bad4 = s.bad5 = NAN;
    }
    out.push_back(s);
  }
  return out;
}

std::string results_json(const std::vector<SceneResult>& results,
                         const std::vector<MethodSummary>& summary, const std::string& settings) {
  std::string scenes = "[";
  for (std::size_t k = 0; k < results.size(); ++k) {
    const SceneResult& r = results[k];
    json::Object o;
    o.str("scene", r.scene).boolean("ok", r.ok);
    if (!r.ok) {
      o.str("error", r.error);
    } else {
      o.num("rows", r.rows).num("cols", r.cols);
      std::string ms = "{";
      for (std::size_t j = 0; j < r.methods.size(); ++j) {
        const MethodResult& mr = r.methods[j];
        json::Object mo;
        mo.raw("metrics", metrics_json(mr.metrics))
            .num("nodes", mr.stats.nodes)
            .num("edges", mr.stats.edges)
            .num("filled", mr.stats.filled)
            .num("expand_ms", mr.expand_ms, 4);
        ms += (j ? ", " : "") + json::quote(method_name(mr.method)) + ": " + mo.str();
      }
      o.raw("methods", ms + "}");
    }
    scenes += (k ? ",\n  " : "\n  ") + o.str();
  }
  scenes += "\n]";
  std::string means = "{";
  for (std::size_t k = 0; k < summary.size(); ++k) {
    const MethodSummary& s = summary[k];
    json::Object o;
    o.num("scenes", s.scenes)
        .num("hints", s.hints, 8)
        .num("density", s.density)
        .num("mae", s.mae)
        .num("bad2", s.bad2)
        .num("bad3", s.bad3)
        .num("bad4", s.bad4)
        .num("bad5", s.bad5)
        .num("coverage", s.coverage)
        .num("expand_ms", s.expand_ms, 4);
    means += (k ? ", " : "") + json::quote(method_name(s.method)) + ": " + o.str();
  }
  means += "}";
  return "{\"settings\": " + settings + ",\n \"scenes\": " + scenes + ",\n \"mean\": " + means +
         "}\n";
}

std::string results_csv(const std::vector<SceneResult>& results) {
  std::ostringstream os;
  os << "scene,method,hints,density,mae,bad2,bad3,bad4,bad5,coverage,valid,nodes,edges,filled,"
        "expand_ms,error\n";
  char buf[512];
  for (const SceneResult& r : results) {
    if (!r.ok) {
      std::string e = r.error;
      for (char& ch : e) ch = ch == '"' ? '\'' : ch;
      os << r.scene << ",,,,,,,,,,,,,,,\"" << e << "\"\n";
      continue;
    }
    for (const MethodResult& mr : r.methods) {
      const Metrics& m = mr.metrics;
      std::snprintf(buf, sizeof buf,
                    "%s,%s,%llu,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%llu,%llu,%llu,%llu,%.4g,\n",
                    r.scene.c_str(), method_name(mr.method),
                    static_cast<unsigned long long>(m.pred_valid), m.density, m.mae, m.bad2, m.bad3,
                    m.bad4, m.bad5, m.coverage, static_cast<unsigned long long>(m.valid),
                    static_cast<unsigned long long>(mr.stats.nodes),
                    static_cast<unsigned long long>(mr.stats.edges),
                    static_cast<unsigned long long>(mr.stats.filled), mr.expand_ms);
      os << buf;
    }
  }
  return os.str();
}

std::string results_table(const std::vector<SceneResult>& results,
                          const std::vector<MethodSummary>& summary) {
  std::ostringstream os;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-30s %-7s %8s %8s %8s %7s\n", "scene", "method", "hints",
                "density", "MAE", "bad-3");
  os << buf;
  auto fmt = [](double v, const char* f) {
    char b[32];
    if (!std::isfinite(v)) return std::string("-");
    std::snprintf(b, sizeof b, f, v);
    return std::string(b);
  };
  for (const SceneResult& r : results) {
    if (!r.ok) {
      std::snprintf(buf, sizeof buf, "%-30s FAILED: %s\n", r.scene.c_str(), r.error.c_str());
      os << buf;
      continue;
    }
    bool first = true;
    for (const MethodResult& mr : r.methods) {
      std::snprintf(buf, sizeof buf, "%-30s %-7s %8llu %8s %8s %7s\n", first ? r.scene.c_str() : "",
                    method_name(mr.method), static_cast<unsigned long long>(mr.metrics.pred_valid),
                    (fmt(mr.metrics.density, "%.2f") + "%").c_str(),
                    fmt(mr.metrics.mae, "%.3f").c_str(),
                    (fmt(mr.metrics.bad3, "%.1f") + "%").c_str());
      os << buf;
      first = false;
    }
  }
  for (const MethodSummary& s : summary) {
    const std::string label = "mean (" + std::to_string(s.scenes) + " scenes)";
    std::snprintf(buf, sizeof buf, "%-30s %-7s %8.0f %8s %8s %7s\n", label.c_str(),
                  method_name(s.method), s.hints, (fmt(s.density, "%.2f") + "%").c_str(),
                  fmt(s.mae, "%.3f").c_str(), (fmt(s.bad3, "%.1f") + "%").c_str());
    os << buf;
  }
  return os.str();
}

}  // namespace eval
}  // namespace vhx
