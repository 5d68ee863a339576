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

} // namespace granflow
