// The command-line tools' inputs: files and folders of CommonRoad files.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <hype/io/commonroad.hpp>

namespace hype_tools {

/// The CommonRoad files of `inputs` in order: a folder's files (hype::io::list_commonroad_files; a folder
/// that cannot be listed is reported on stderr and skipped), a file as it is. A path that does not exist
/// is reported and ends the tool with exit code 2.
inline std::vector<std::filesystem::path> files_of(const std::vector<std::filesystem::path>& inputs, const char* tool) {
    std::vector<std::filesystem::path> out;
    for (const auto& in : inputs) {
        std::error_code ec;
        if (std::filesystem::is_directory(in, ec)) {
            try {
                for (const auto& f : hype::io::list_commonroad_files(in)) out.push_back(f);
            } catch (const std::exception& e) {
                std::fprintf(stderr, "%s: %s\n", tool, e.what());
            }
        } else if (std::filesystem::exists(in, ec)) {
            out.push_back(in);
        } else {
            std::fprintf(stderr, "%s: %s does not exist\n", tool, in.string().c_str());
            std::exit(2);
        }
    }
    return out;
}

/// The site of a file: its name up to the first '-' (USA_US101-3_3_T-1.xml -> USA_US101).
inline std::string site_of(const std::filesystem::path& file) {
    const std::string stem = file.stem().string();
    const auto dash = stem.find('-');
    return dash == std::string::npos || dash == 0 ? stem : stem.substr(0, dash);
}

/// A progress bar on stderr: `done` of `total`, and what is being worked on.
inline void progress_bar(std::size_t done, std::size_t total, const std::string& what) {
    const int width = 30;
    const int filled = total ? static_cast<int>(width * done / total) : width;
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu  %-40.40s", filled, "##############################", width - filled, "", done,
                 total, what.c_str());
    std::fflush(stderr);
}

}  // namespace hype_tools
