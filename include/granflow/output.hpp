#pragma once
// Outputs appear complete or not at all: each is written under a temporary name and renamed
// when finished; a run that fails removes its temporaries and leaves earlier files untouched.

#include <filesystem>
#include <string>

namespace granflow {

class PendingFile {
  public:
    explicit PendingFile(std::filesystem::path final_path);
    ~PendingFile(); // removes the temporary unless committed
    PendingFile(const PendingFile&) = delete;
    PendingFile& operator=(const PendingFile&) = delete;

    const std::filesystem::path& temporary() const { return temporary_; }
    const std::filesystem::path& final_path() const { return final_; }
    void commit(); // atomic rename onto the final name

  private:
    std::filesystem::path final_, temporary_;
    bool committed_ = false;
};

// Creates the directory (and parents); InputError naming it when impossible or not writable.
void prepare_output_directory(const std::filesystem::path& dir);

// Writes text atomically (temporary + rename).
void write_text_file(const std::filesystem::path& path, const std::string& text);

// True when DIR holds the outputs of a run that reached its end: summary.json parses, names
// no error, and every status or stop_reason in it is "tau_end reached".
bool complete_output(const std::filesystem::path& dir);

// Keeps the last complete output of a run directory OUT while a new run writes there. At the
// start a complete OUT is moved aside to OUT.previous (and what an earlier killed run left is
// sorted out: a stale OUT.previous goes back to OUT unless OUT is complete, temporaries of
// processes that no longer exist are removed). The run then writes OUT as usual. finish(true)
// drops OUT.previous; finish(false) (failed or interrupted) moves the partial outputs to
// OUT.partial and OUT.previous back to OUT. A kill at any instant leaves the last complete
// output readable, in OUT or OUT.previous.
class OutputGuard {
  public:
    explicit OutputGuard(std::filesystem::path out);
    // Where the partial outputs went ("" if there was no earlier output to keep: they stay in
    // OUT).
    std::filesystem::path finish(bool complete);

  private:
    std::filesystem::path out_, previous_;
    bool kept_ = false;
};

} // namespace granflow
