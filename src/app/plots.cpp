#include "plots.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace simffd::app {

namespace fs = std::filesystem;

std::string per_frame_csv(std::span<const FrameRecord> frames) {
    std::ostringstream s;
    s << "frame,time,tip_angle_deg,tip_lift,max_lift,max_displacement,mean_displacement,max_stretch,"
         "inverted_tets,max_temperature,burning_fraction,charred_fraction,lattice_change,max_risk,mean_lift\n";
    char line[512];
    for (const FrameRecord& r : frames) {
        std::snprintf(line, sizeof line, "%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%zu,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", r.frame,
                      r.time, r.tip_angle_deg, r.tip_lift, r.max_lift, r.max_displacement, r.mean_displacement,
                      r.max_stretch, r.inverted_tets, r.max_temperature, r.burning_fraction, r.charred_fraction,
                      r.lattice_change, r.max_risk, r.mean_lift);
        s << line;
    }
    return s.str();
}

std::string gnuplot_script(bool match_model) {
    std::ostringstream s;
    s << "# simffd: per-frame metrics of the run (per_frame.csv) -> plots.png.  Rerun: gnuplot plots.gp\n"
         "set datafile separator ','\n"
         "set key autotitle columnhead\n"
         "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) {\n"
         "  set terminal pngcairo size 1280,900 font 'sans,10'\n"
         "} else {\n"
         "  set terminal png size 1280,900\n"
         "}\n"
         "set output 'plots.png'\n"
         "set multiplot layout 2,2 title 'simffd per-frame metrics (x: simulated seconds)'\n"
         "set grid\n"
         "set xlabel 'time (s)'\n"
         "set key top left\n";
    if (match_model)
        s << "set title 'bend'\nset ylabel 'tip angle (deg)'\nset y2label 'lift (cm)'\nset y2tics\nset ytics nomirror\n"
             "plot 'per_frame.csv' using 2:3 with lines lw 2 title 'tip angle (deg)', \\\n"
             "     '' using 2:4 axes x1y2 with lines lw 2 title 'tip lift', \\\n"
             "     '' using 2:5 axes x1y2 with lines lw 2 title 'max lift'\n";
    else
        s << "set title 'lift'\nset ylabel 'lift (cm)'\nunset y2tics\n"
             "plot 'per_frame.csv' using 2:4 with lines lw 2 title 'max corner lift', \\\n"
             "     '' using 2:5 with lines lw 2 title 'max vertex lift'\n";
    s << "unset y2tics\nunset y2label\nset ytics mirror\n"
         "set title 'displacement and lattice change (fraction of the diagonal)'\nset ylabel 'fraction'\n"
         "plot 'per_frame.csv' using 2:6 with lines lw 2 title 'max displacement', \\\n"
         "     '' using 2:7 with lines lw 2 title 'mean displacement', \\\n"
         "     '' using 2:13 with lines lw 2 title 'max lattice change / frame'\n"
         "set title 'springs and tetrahedra'\nset ylabel 'worst stretch L/L0'\nset y2label 'inverted tets'\n"
         "set y2tics\nset ytics nomirror\nset y2range [0:*]\n"
         "plot 'per_frame.csv' using 2:8 with lines lw 2 title 'worst stretch', \\\n"
         "     '' using 2:9 axes x1y2 with steps lw 2 title 'inverted tets'\n"
         "set title 'burn'\nset ylabel 'max temperature (K)'\nset y2label 'fraction of vertices'\n"
         "set y2range [0:1]\n"
         "plot 'per_frame.csv' using 2:10 with lines lw 2 title 'max temperature', \\\n"
         "     '' using 2:11 axes x1y2 with lines lw 2 title 'burning', \\\n"
         "     '' using 2:12 axes x1y2 with lines lw 2 title 'charred'\n"
         "unset multiplot\n";
    return s.str();
}

int run_program(const std::vector<std::string>& argv, const fs::path& cwd, const fs::path& log) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = -1;
    const int err = posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (err == ENOENT) return 127;
    if (err != 0) return -1;
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0)
        if (errno != EINTR) return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

namespace {

std::string tail_of(const fs::path& log) {
    std::ifstream in(log);
    std::string text((std::istreambuf_iterator<char>(in)), {}), last;
    std::istringstream lines(text);
    for (std::string l; std::getline(lines, l);)
        if (!l.empty()) last = l;
    return last;
}

ToolResult run_tool(const std::vector<std::string>& argv, const fs::path& dir, const std::string& product,
                    const std::string& package) {
    const fs::path log = fs::absolute(dir) / (product + ".log.tmp0");
    const int rc = run_program(argv, dir, log);
    ToolResult r;
    if (rc == 0) {
        r.ran = true;
    } else if (rc == 127) {
        r.note = "no " + product + ": the '" + argv[0] + "' program is not installed (apt-get install " + package + ")";
    } else {
        const std::string why = tail_of(log);
        r.note = "no " + product + ": '" + argv[0] + "' failed (exit " + std::to_string(rc) + ")" +
                 (why.empty() ? "" : ": " + why);
    }
    std::error_code ec;
    fs::remove(log, ec);
    if (!r.ran) fs::remove(dir / product, ec);
    return r;
}

}  // namespace

ToolResult draw_plots(const fs::path& dir) {
    return run_tool({"gnuplot", "plots.gp"}, dir, "plots.png", "gnuplot-nox");
}

ToolResult encode_video(const fs::path& dir, double fps) {
    char rate[32];
    std::snprintf(rate, sizeof rate, "%g", fps);
    // Even width and height (yuv420p needs them), H.264 that every player plays.
    return run_tool({"ffmpeg", "-nostdin", "-y", "-loglevel", "error", "-framerate", rate, "-i",
                     "frames/frame_%04d.png", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264",
                     "-pix_fmt", "yuv420p", "-movflags", "+faststart", "animation.mp4"},
                    dir, "animation.mp4", "ffmpeg");
}

}  // namespace simffd::app
