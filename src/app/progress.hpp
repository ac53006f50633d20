// Progress of a run on stderr (issue 15.5). On a terminal: one line rewritten in place,
//   [##########....................]  24/72 frames  8.1 s  ETA 16.2 s
// Otherwise (a log, a pipe, CI): a plain line at every 10% of the frames,
//   simffd: 24/72 frames (30%), 8.1 s, ETA 16.2 s
// The ETA is the elapsed time per frame so far times the frames left.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

namespace simffd::app {

class Progress {
public:
    // enabled false: prints nothing. terminal: whether stderr is a terminal (isatty).
    Progress(bool enabled, bool terminal, std::FILE* out = stderr);
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    void operator()(int done, int total);

    // "12.3 s", "4 min 05 s", "1 h 02 min".
    static std::string duration(double seconds);

private:
    bool enabled_, terminal_, drawn_ = false, finished_ = false;
    int last_decile_ = 0;
    std::FILE* out_;
    std::chrono::steady_clock::time_point start_;
};

}  // namespace simffd::app
