#include "progress.hpp"

#include <cmath>

namespace simffd::app {

Progress::Progress(bool enabled, bool terminal, std::FILE* out)
    : enabled_(enabled), terminal_(terminal), out_(out), start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() {
    if (enabled_ && terminal_ && drawn_ && !finished_) std::fputc('\n', out_);  // cut short
}

std::string Progress::duration(double s) {
    char b[48];
    if (!std::isfinite(s) || s < 0) return "?";
    if (s < 60)
        std::snprintf(b, sizeof b, "%.1f s", s);
    else if (s < 3600)
        std::snprintf(b, sizeof b, "%d min %02d s", int(s / 60), int(s) % 60);
    else
        std::snprintf(b, sizeof b, "%d h %02d min", int(s / 3600), int(s / 60) % 60);
    return b;
}

void Progress::operator()(int done, int total) {
    if (!enabled_ || total <= 0) return;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const std::string eta = done > 0 ? duration(s / done * (total - done)) : "?";
    if (terminal_) {
        const int width = 30, fill = done * width / total;
        std::fprintf(out_, "\r[%s%s] %d/%d frames  %s  ETA %s\033[K", std::string(fill, '#').c_str(),
                     std::string(width - fill, '.').c_str(), done, total, duration(s).c_str(), eta.c_str());
        drawn_ = true;
        if (done >= total && !finished_) std::fputc('\n', out_), finished_ = true;  // before the report
        std::fflush(out_);
        return;
    }
    const int decile = int(std::int64_t(done) * 10 / total);
    if (decile <= last_decile_) return;
    last_decile_ = decile;
    std::fprintf(out_, "simffd: %d/%d frames (%d%%), %s, ETA %s\n", done, total, int(std::int64_t(done) * 100 / total),
                 duration(s).c_str(), eta.c_str());
    std::fflush(out_);
}

}  // namespace simffd::app
