// Links against an installed vhx and expands the spec's worked example on
// every backend this machine can run.
#include <cstdio>

#include <vhx/vhx.h>

int main() {
  vhx::HintMap hints(5, 12);
  hints.at(2, 5) = 10.f;
  hints.at(2, 9) = 14.f;
  for (vhx::Backend b : vhx::available_backends()) {
    vhx::HintMap out(5, 12);
    vhx::ExpandStats stats;
    const vhx::Status s =
        vhx::graph_expand(hints.view(), nullptr, out.view(), vhx::GraphOptions{}, &stats, b);
    if (!s.ok()) {
      std::fprintf(stderr, "vhx_downstream: %s\n", s.to_string().c_str());
      return 1;
    }
    std::printf("vhx %s on %s: row 2 = %g %g %g %g %g (%llu edge, %llu filled)\n",
                VHX_VERSION_STRING, vhx::backend_name(b), out.at(2, 5), out.at(2, 6), out.at(2, 7),
                out.at(2, 8), out.at(2, 9), static_cast<unsigned long long>(stats.edges),
                static_cast<unsigned long long>(stats.filled));
    if (out.at(2, 7) != 12.f) return 1;
  }
  std::printf("CUDA backend: %s\n",
              vhx::cuda_built() ? vhx::cuda_device_description().c_str() : "not built");
  return 0;
}
