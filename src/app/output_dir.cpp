#include "output_dir.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <regex>
#include <system_error>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <simffd/error.hpp>

namespace simffd::app {

namespace fs = std::filesystem;

std::string errno_message(const std::string& what) { return what + ": " + std::strerror(errno); }

bool OutputDir::ours(const std::string& name) {
    static const std::regex pattern(
        R"((frames|meshes|summary\.json|contact_sheet\.png|animation\.glb|animation\.mp4|per_frame\.csv|plots\.png|plots\.gp)(\.tmp\d+)?)");
    return std::regex_match(name, pattern);
}

OutputDir::OutputDir(fs::path dir) {
    if (dir.empty()) dir = ".";
    dir_ = fs::absolute(dir).lexically_normal();
    if (dir_.filename().empty()) dir_ = dir_.parent_path();  // "out/" → "out"
    const fs::path parent = dir_.parent_path();
    const std::string name = dir_.filename().string();
    const std::string shown = dir.string();

    std::error_code ec;
    if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec))
        throw Error("cannot create output directory '" + shown + "': " + std::strerror(ENOTDIR) +
                    " (a file of that name exists)");
    fs::create_directories(parent, ec);
    if (ec) throw Error("cannot create output directory '" + shown + "': " + ec.message());

    const fs::path lock = parent / ("." + name + ".lock");
    // Read-only is enough for flock, and lets another user's run lock a root-made file.
    lock_fd_ = ::open(lock.c_str(), O_RDONLY | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd_ < 0)
        throw Error(errno_message("cannot create output directory '" + shown + "': cannot open the lock file '" +
                                  lock.string() + "'"));
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
        const int err = errno;
        ::close(lock_fd_);
        lock_fd_ = -1;
        if (err == EWOULDBLOCK)
            throw Error("output directory '" + shown + "' is in use by another simffd run (lock '" +
                        lock.string() + "' is held); wait for it or choose another --out");
        errno = err;
        throw Error(errno_message("cannot lock '" + lock.string() + "'"));
    }

    // With the lock held no other run uses the staging directories: those left are a
    // killed run's.
    const std::string prefix = "." + name + ".tmp-";
    for (auto& e : fs::directory_iterator(parent, ec))
        if (e.path().filename().string().rfind(prefix, 0) == 0) fs::remove_all(e.path(), ec);

    staging_ = parent / (prefix + std::to_string(::getpid()));
    if (!fs::create_directory(staging_, ec) || ec) {
        const std::string why = ec ? ec.message() : "exists";
        ::close(lock_fd_);
        lock_fd_ = -1;
        throw Error("cannot create output directory '" + shown + "': cannot create '" + staging_.string() +
                    "': " + why);
    }
}

OutputDir::~OutputDir() {
    std::error_code ec;
    if (!committed_ && !staging_.empty()) fs::remove_all(staging_, ec);
    if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the flock
}

// Files the user keeps in DIR (not simffd's) move from the earlier set `from` to the new
// DIR. False when one could not be moved: then `from` is kept.
bool OutputDir::carry_over(const fs::path& from) const {
    std::error_code ec;
    bool ok = true;
    for (auto& e : fs::directory_iterator(from, ec)) {
        const std::string n = e.path().filename().string();
        if (ours(n)) continue;
        std::error_code ec2;
        fs::rename(e.path(), dir_ / n, ec2);
        if (ec2) {
            std::fprintf(stderr, "simffd: warning: cannot move '%s' into the new output set (%s); the earlier set is kept in '%s'\n",
                         e.path().string().c_str(), ec2.message().c_str(), from.string().c_str());
            ok = false;
        }
    }
    return ok;
}

void OutputDir::commit() {
    std::error_code ec;
    if (!fs::is_directory(dir_, ec)) {
        if (::rename(staging_.c_str(), dir_.c_str()) != 0)
            throw Error(errno_message("cannot move the new output set to '" + dir_.string() + "'"));
        committed_ = true;
        return;
    }
    fs::path old = staging_;  // after the exchange: the earlier set
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, dir_.c_str(), RENAME_EXCHANGE) != 0) {
        if (errno != EINVAL && errno != ENOSYS)
            throw Error(errno_message("cannot replace '" + dir_.string() + "' with the new output set"));
        // No atomic exchange on this file system: move the earlier set aside, the new one in.
        old = staging_.string() + "-old";
        if (::rename(dir_.c_str(), old.c_str()) != 0)
            throw Error(errno_message("cannot move the earlier output set '" + dir_.string() + "' aside"));
        if (::rename(staging_.c_str(), dir_.c_str()) != 0) {
            const int err = errno;
            ::rename(old.c_str(), dir_.c_str());
            errno = err;
            throw Error(errno_message("cannot move the new output set to '" + dir_.string() + "'"));
        }
    }
    committed_ = true;
    if (carry_over(old)) fs::remove_all(old, ec);
}

}  // namespace simffd::app
