// hype_export: training shards for the reference networks from CommonRoad files (docs/training.md).
//
// Samples are hype_evaluate's cases (every agent with 1 s of history and 3 s of logged future, at
// planning times `--stride` steps apart), in a fixed order (files as listed, agents in file order,
// steps ascending); sample j goes to shard j % N. Each sample is built by hype::training_sample_builder,
// the code the planner and hype::proposal_net_model run (hype/data/training_sample.hpp gives the
// tensors), and written in files of at most --samples-per-file samples:
//   OUT/<part>-<I>-of-<N>-<k>.safetensors   (<part>: the --part name, or "samples")
//
//   hype_export [DIR_OR_FILE ...] --out DIR [--stride N] [--shard I/N] [--downsample 1|2|4 | --full-resolution]
//               [--split FILE --part NAME] [--samples-per-file N] [--dense] [--prior] [--max-cases N] [--quiet]
//
// --dense writes X, E and Y as float32 instead of bit-packed (a check of readers; 8 to 32 times larger).
// --prior also writes the constant-velocity occupancy a prior U-Net corrects (tensors prior and
// prior_plain, 300 kB per sample at 1 m; training_sample.hpp).
// With --split, only the files the split's list NAME names (by file stem or scenario id) are read; the
// split file is JSON: {"validation": [names], "train": [names], ...} (tools/train/split.json). A file
// that cannot be read, and a case the builders refuse, are reported on stderr and skipped; the rest is
// exported. Exit code 0 when every file was read, 1 when some were skipped or no sample was exported,
// 2 for bad arguments.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <hype/io/commonroad.hpp>
#include <hype/nn/safetensors.hpp>
#include <hype/data/training_sample.hpp>
#include <hype/scene/route.hpp>
#include <hype/scene/scene.hpp>

#include "cli.hpp"
#include "inputs.hpp"
#include "progress.hpp"

namespace {

hype_tools::command_line& command() {
    static hype_tools::command_line cl(
        "hype_export", "hype_export: training shards (safetensors) from CommonRoad files (docs/training.md)",
        "A file that cannot be read is reported and skipped, and the exit code is then 1 (--strict: stop at it).");
    return cl;
}

[[noreturn]] void usage(const std::string& msg) { command().fail(msg); }

struct output {
    std::filesystem::path dir;
    std::string prefix;
    std::size_t shard = 0, shards = 1, files_written = 0, bytes_written = 0;
    bool dense = false;
    std::vector<std::string> names, sites;
    std::map<std::string, std::string> extra;

    void flush(hype::training_shard& s) {
        if (s.empty()) return;
        const std::filesystem::path path = dir / fmt::format("{}-{:05}-of-{:05}-{:05}.safetensors", prefix, shard, shards, files_written);
        s.write(path, names, sites, extra, dense);
        ++files_written;
        std::error_code ec;
        bytes_written += static_cast<std::size_t>(std::filesystem::file_size(path, ec));
        s.clear();
    }
};

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::filesystem::path> inputs;
    std::filesystem::path out_dir, split_file;
    std::string part;
    int stride = 10;
    hype_tools::shard_option sh;
    std::size_t per_file = 256, max_cases = 0, downsample = 4;
    bool quiet = false, dense = false, strict = false, prior = false, full_resolution = false;
    {
        hype_tools::command_line& cl = command();
        CLI::App& app = cl.app();
        cl.add_inputs(inputs, "folders of CommonRoad files, or files (default: the bundled scenes)");
        app.add_option("--out", out_dir, "the folder of the shards (required)")->type_name("DIR");
        cl.add_whole("--stride", stride, 1, 1000, "steps between planning times (default 10)");
        cl.add_shard(sh, "samples");
        cl.add_whole("--downsample", downsample, 1, 4, "the U-Net's output cells: 1, 2 or 4 grid cells (default 4)");
        app.add_flag("--full-resolution", full_resolution, "the same as --downsample 1");
        cl.add_split(split_file, part);
        cl.add_whole("--samples-per-file", per_file, 1, 100'000, "samples per safetensors file (default 256)");
        app.add_flag("--dense", dense, "X, E and Y as float32 instead of bit-packed (a check of readers; 8 to 32 times larger)");
        app.add_flag("--prior", prior, "also the constant-velocity occupancy a prior U-Net corrects (300 kB per sample at 1 m)");
        cl.add_max_cases(max_cases, "samples");
        cl.add_strict_quiet(strict, quiet);
        cl.parse(argc, argv);
    }
    const std::size_t shard = sh.index, shards = sh.count;
    if (full_resolution) downsample = 1;
    if (out_dir.empty()) usage("--out DIR is required");
    if (downsample == 3) usage("--downsample must be 1, 2 or 4");
    if (inputs.empty()) inputs.emplace_back(HYPE_DATA_DIR "/commonroad");
    std::vector<std::filesystem::path> files = hype_tools::files_of(inputs, "hype_export");
    std::set<std::string> wanted;
    if (!split_file.empty()) wanted = hype_tools::split_part(split_file, part, "hype_export");

    hype::training_sample_config cfg;
    cfg.downsample = downsample;
    cfg.prior = prior;
    try {
        cfg.validate();
    } catch (const hype::invalid_argument& e) {
        usage(e.what());
    }
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    if (!std::filesystem::is_directory(out_dir, ec)) usage("cannot create the output folder " + out_dir.string());

    output out;
    out.dir = out_dir;
    out.prefix = part.empty() ? "samples" : part;
    // Files of an earlier export of this shard would be read with the new ones: remove them; report
    // shards of the same prefix with another shard count.
    {
        const std::string mine = fmt::format("{}-{:05}-of-{:05}-", out.prefix, shard, shards), count_tag = fmt::format("-of-{:05}-", shards);
        std::size_t removed = 0, other = 0;
        for (const auto& de : std::filesystem::directory_iterator(out_dir, ec)) {
            const std::string n = de.path().filename().string();
            if (n.size() < 12 || n.compare(n.size() - 12, 12, ".safetensors") != 0 || n.rfind(out.prefix + "-", 0) != 0) continue;
            if (n.rfind(mine, 0) == 0) {
                std::filesystem::remove(de.path(), ec);
                ++removed;
            } else if (n.find(count_tag) == std::string::npos) {
                ++other;
            }
        }
        if (removed) fmt::print(stderr, "hype_export: removed {} file(s) of an earlier export of this shard\n", removed);
        if (other)
            fmt::print(stderr, "hype_export: {} holds {} '{}' file(s) of another shard count; readers of the folder will read them too\n",
                         out_dir.string().c_str(), other, out.prefix.c_str());
    }
    out.shard = shard;
    out.shards = shards;
    out.dense = dense;
    out.extra = {{"stride", std::to_string(stride)}, {"shard", std::to_string(shard) + "/" + std::to_string(shards)},
                 {"split_part", part}, {"tool", "hype_export"}};
    // The scenes, read once each (a bad file is reported and skipped); with a split, only its files.
    std::vector<hype::scene> scenes;
    std::size_t unreadable = 0;
    std::set<std::string> matched;
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& f : files) {
        try {
            hype::scene sc = hype_tools::read_scene("hype_export", f);
            if (!wanted.empty()) {  // with a split: the file's stem, name or scenario id must be on the list
                const std::string n = hype_tools::split_name(wanted, f, sc.id);
                if (n.empty()) continue;
                matched.insert(n);
            }
            out.names.push_back(f.filename().string());
            out.sites.push_back(hype_tools::site_of(f));
            scenes.push_back(std::move(sc));
        } catch (const std::exception& e) {
            if (hype_tools::stop_at_unreadable("hype_export", f, e, strict)) return 1;
            ++unreadable;
        }
    }
    if (!wanted.empty()) hype_tools::report_unmatched(wanted, matched, part, "hype_export");
    // The samples of this shard.
    struct job {
        std::size_t scene, ego;
        int step;
    };
    std::vector<job> jobs;
    std::size_t index = 0;
    for (std::size_t s = 0; s < scenes.size(); ++s)
        for (std::size_t e = 0; e < scenes[s].agents.size(); ++e) {
            if (!hype::can_be_ego(scenes[s].agents[e])) continue;  // a pedestrian, a cyclist, a static obstacle
            for (int step : hype::planning_steps(scenes[s], e, cfg.layout.history_steps, cfg.layout.future_steps, stride))
                if (index++ % shards == shard && (!max_cases || jobs.size() < max_cases)) jobs.push_back({s, e, step});
        }

    hype::training_sample_builder builder(cfg);
    hype::training_shard buffer(cfg);
    std::size_t done = 0, refused = 0;
    hype_tools::progress_bar bar(jobs.size(), !quiet);
    for (std::size_t k = 0; k < jobs.size(); ++k) {
        const job& j = jobs[k];
        const hype::scene& sc = scenes[j.scene];
        try {
            const hype::planning_case c = hype::make_case(sc, j.ego, j.step, cfg.layout.history_steps, cfg.layout.future_steps);
            buffer.add(builder.build(c, hype::logged_route(c)), static_cast<std::int32_t>(j.scene));
            ++done;
        } catch (const hype::invalid_argument& e) {
            ++refused;
            fmt::print(stderr, "{}hype_export: {} ego {} step {}: {} (skipped)\n", bar.line_break(), out.names[j.scene], sc.agents[j.ego].id,
                       j.step, e.what());
        }
        try {
            if (buffer.size() >= per_file) out.flush(buffer);
        } catch (const std::exception& e) {
            fmt::print(stderr, "hype_export: {}\n", e.what());
            return 1;
        }
        bar.update(k + 1, sc.id, 8);
    }
    try {
        out.flush(buffer);
    } catch (const std::exception& e) {
        fmt::print(stderr, "hype_export: {}\n", e.what());
        return 1;
    }
    bar.finish();
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("hype_export: %zu samples (%zu refused) from %zu files (%zu unreadable), shard %zu/%zu, stride %d, downsample %zu\n",
                done, refused, scenes.size(), unreadable, shard, shards, stride, downsample);
    std::printf("hype_export: %zu file(s) in %s, %.1f MB, %.1f kB per sample; %.1f s, %.1f samples/s\n", out.files_written,
                out_dir.string().c_str(), static_cast<double>(out.bytes_written) / 1e6,
                done ? static_cast<double>(out.bytes_written) / 1e3 / static_cast<double>(done) : 0.0, seconds,
                seconds > 0.0 ? static_cast<double>(done) / seconds : 0.0);
    hype_tools::report_skipped("hype_export", unreadable, files.size());
    return (unreadable || refused || done == 0) ? 1 : 0;
}
