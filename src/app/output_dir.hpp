// The output directory of a run as one consistent set (issue 16.4).
//
// A run never writes into DIR itself. It takes an exclusive lock (flock on `.NAME.lock`
// beside DIR, NAME = DIR's file name), builds every output in a staging directory
// `.NAME.tmp-PID` beside DIR, and when the run has finished swaps the staging directory in
// with one rename (renameat2 RENAME_EXCHANGE: the old set is replaced atomically; where the
// file system cannot exchange, two renames). So:
//   - a second run on the same DIR while one is running fails at once (exit 1, "in use");
//   - a run that fails or is killed leaves the earlier complete set exactly as it was
//     (its staging directory is removed on failure, or by the next run after a kill);
//   - a new set never carries files of an earlier run (no stale frames beside a new summary).
// Files in DIR that simffd does not write (say notes.txt) are moved over to the new set.
#pragma once

#include <filesystem>
#include <string>

namespace simffd::app {

class OutputDir {
public:
    // Locks DIR (throws simffd::Error at once if another run holds the lock), removes
    // staging directories left by killed runs, and creates a fresh staging directory.
    explicit OutputDir(std::filesystem::path dir);
    // Without commit(): removes the staging directory, DIR untouched. Releases the lock.
    ~OutputDir();
    OutputDir(const OutputDir&) = delete;
    OutputDir& operator=(const OutputDir&) = delete;

    // Where this run writes its files.
    const std::filesystem::path& staging() const { return staging_; }
    const std::filesystem::path& final_dir() const { return dir_; }
    // Swaps the staging directory in as DIR; the earlier set is removed. Throws on failure
    // (then DIR still holds the earlier set).
    void commit();

    // True for the names simffd writes in DIR (and their temporary files).
    static bool ours(const std::string& top_level_name);

private:
    bool carry_over(const std::filesystem::path& from) const;
    std::filesystem::path dir_, staging_;
    int lock_fd_ = -1;
    bool committed_ = false;
};

// "what: strerror(errno)" for messages of failed system calls.
std::string errno_message(const std::string& what);

}  // namespace simffd::app
