// Per-frame table, plots and video of a run (issue 15.3):
//   per_frame.csv  one row per frame (the FrameRecord fields, a header line);
//   plots.gp       the gnuplot script that draws plots.png from per_frame.csv (kept, so a
//                  user can edit and rerun it: `cd DIR && gnuplot plots.gp`);
//   plots.png      drawn by the `gnuplot` program when installed;
//   animation.mp4  encoded from frames/frame_%04d.png by the `ffmpeg` program when installed.
// A missing program is not a failure: the functions return a note for stderr and summary.json.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "run.hpp"

namespace simffd::app {

std::string per_frame_csv(std::span<const FrameRecord> frames);
std::string gnuplot_script(bool match_model);  // true: a 1×1×N chain (bends_as_chain)

// The outcome of running a helper program.
struct ToolResult {
    bool ran = false;      // the program was found and exited 0
    std::string note;      // why not, for stderr and summary.json ("" when ran)
};

// Runs argv (argv[0] looked up in PATH) in directory `cwd`, stdin from /dev/null, stdout
// and stderr to `log` (a file, truncated). Returns the exit status, 127 when the program
// is not found, or -1 when it could not be started.
int run_program(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
                const std::filesystem::path& log);

// In `dir` (which holds per_frame.csv and plots.gp): gnuplot plots.gp → plots.png.
ToolResult draw_plots(const std::filesystem::path& dir);
// In `dir` (which holds frames/): ffmpeg → animation.mp4 at `fps`.
ToolResult encode_video(const std::filesystem::path& dir, double fps);

}  // namespace simffd::app
