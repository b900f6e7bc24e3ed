// The vhx tool's commands. Each parses its arguments, loads files, calls the
// library and writes files; none holds an algorithm of its own.
#pragma once

#include "apps/vhx/args.h"
#include "vhx/graph.h"
#include "vhx/linear.h"

namespace vhx_cli {

int cmd_expand(int argc, char** argv);
int cmd_colorize(int argc, char** argv);
int cmd_demo(int argc, char** argv);
int cmd_metrics(int argc, char** argv);
int cmd_eval(int argc, char** argv);
int cmd_hints(int argc, char** argv);
int cmd_info(int argc, char** argv);
int cmd_stereo(int argc, char** argv);
// vhx expand --hints-dir / --out-dir (apps/vhx/cmd_expand_dir.cpp).
int expand_dir(const Args& a, const std::string& method, const vhx::GraphOptions& gopt,
               const vhx::LinearOptions& lopt, vhx::Backend backend);

// Declares and reads the expansion options shared by expand and eval:
// --radius --tau --order --max-edges --tiles --no-extrapolate --border-tiles.
void declare_expansion_options(Args& a);
vhx::Status read_expansion_options(const Args& a, vhx::GraphOptions* g, vhx::LinearOptions* l);

}  // namespace vhx_cli
