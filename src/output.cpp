#include "granflow/output.hpp"

#include "granflow/scene.hpp"

#include <fstream>
#include <system_error>
#include <unistd.h>

namespace granflow {

PendingFile::PendingFile(std::filesystem::path final_path) : final_(std::move(final_path)) {
    temporary_ = final_;
    temporary_ += ".tmp." + std::to_string(::getpid());
}

PendingFile::~PendingFile() {
    if (!committed_) {
        std::error_code ec;
        std::filesystem::remove(temporary_, ec);
    }
}

void PendingFile::commit() {
    std::error_code ec;
    std::filesystem::rename(temporary_, final_, ec);
    if (ec) throw InputError(final_.string() + ": cannot move output into place: " + ec.message());
    committed_ = true;
}

void prepare_output_directory(const std::filesystem::path& dir) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec || !std::filesystem::is_directory(dir))
        throw InputError(dir.string() + ": cannot create output directory" +
                         (ec ? ": " + ec.message() : ""));
    if (::access(dir.c_str(), W_OK) != 0)
        throw InputError(dir.string() + ": output directory is not writable");
}

void write_text_file(const std::filesystem::path& path, const std::string& text) {
    PendingFile pending(path);
    {
        std::ofstream out(pending.temporary(), std::ios::binary);
        out << text;
        if (!out) throw InputError(path.string() + ": cannot write");
    }
    pending.commit();
}

} // namespace granflow
