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

#include "inputs.hpp"

namespace {

constexpr const char* usage_line =
    "usage: hype_export [DIR_OR_FILE ...] --out DIR [--stride N] [--shard I/N] [--downsample 1|2|4 | --full-resolution]\n"
    "                   [--split FILE --part NAME] [--samples-per-file N] [--dense] [--prior] [--max-cases N] [--strict] [--quiet]";

[[noreturn]] void usage(const std::string& msg) {
    std::fprintf(stderr, "hype_export: %s\n%s\n", msg.c_str(), usage_line);
    std::exit(2);
}

long parse_count(const std::string& s, long lo, long hi, const char* what) {
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (s.empty() || !end || *end != '\0' || v < lo || v > hi) usage(std::string("bad ") + what + " '" + s + "'");
    return v;
}

struct output {
    std::filesystem::path dir;
    std::string prefix;
    std::size_t shard = 0, shards = 1, files_written = 0, bytes_written = 0;
    bool dense = false;
    std::vector<std::string> names, sites;
    std::map<std::string, std::string> extra;

    void flush(hype::training_shard& s) {
        if (s.empty()) return;
        char name[160];
        std::snprintf(name, sizeof name, "%s-%05zu-of-%05zu-%05zu.safetensors", prefix.c_str(), shard, shards, files_written);
        const std::filesystem::path path = dir / name;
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
    std::size_t shard = 0, shards = 1, per_file = 256, max_cases = 0, downsample = 4;
    bool quiet = false, dense = false, strict = false, prior = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) usage(a + " needs a value");
            return argv[++i];
        };
        if (a == "--out") out_dir = value();
        else if (a == "--stride") stride = static_cast<int>(parse_count(value(), 1, 1000, "stride"));
        else if (a == "--shard") {
            const std::string v = value();
            const auto slash = v.find('/');
            if (slash == std::string::npos) usage("--shard takes I/N");
            shards = static_cast<std::size_t>(parse_count(v.substr(slash + 1), 1, 100000, "shard count"));
            shard = static_cast<std::size_t>(parse_count(v.substr(0, slash), 0, 99999, "shard index"));
            if (shard >= shards) usage("--shard I/N needs 0 <= I < N");
        } else if (a == "--downsample") downsample = static_cast<std::size_t>(parse_count(value(), 1, 4, "downsample"));
        else if (a == "--full-resolution") downsample = 1;
        else if (a == "--dense") dense = true;
        else if (a == "--prior") prior = true;
        else if (a == "--split") split_file = value();
        else if (a == "--part") part = value();
        else if (a == "--samples-per-file") per_file = static_cast<std::size_t>(parse_count(value(), 1, 100000, "samples per file"));
        else if (a == "--max-cases") max_cases = static_cast<std::size_t>(parse_count(value(), 1, 100000000, "case count"));
        else if (a == "--quiet") quiet = true;
        else if (a == "--strict") strict = true;
        else if (a == "--help" || a == "-h") {
            std::printf("hype_export: training shards (safetensors) from CommonRoad files (docs/training.md)\n%s\n"
                        "A file that cannot be read is reported and skipped, and the exit code is then 1 (--strict: stop at it).\n",
                        usage_line);
            return 0;
        } else if (!a.empty() && a[0] == '-') usage("unknown option " + a);
        else inputs.emplace_back(a);
    }
    if (out_dir.empty()) usage("--out DIR is required");
    if (downsample == 3) usage("--downsample must be 1, 2 or 4");
    if (split_file.empty() != part.empty()) usage("--split and --part go together");
    if (part.size() > 64 || part.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") != std::string::npos)
        usage("--part must be a name of at most 64 letters, digits, '_' or '-'");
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
        char mine[96], count_tag[32];
        std::snprintf(mine, sizeof mine, "%s-%05zu-of-%05zu-", out.prefix.c_str(), shard, shards);
        std::snprintf(count_tag, sizeof count_tag, "-of-%05zu-", shards);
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
        if (removed) std::fprintf(stderr, "hype_export: removed %zu file(s) of an earlier export of this shard\n", removed);
        if (other)
            std::fprintf(stderr, "hype_export: %s holds %zu '%s' file(s) of another shard count; readers of the folder will read them too\n",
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
    const bool bar = !quiet;
    for (std::size_t k = 0; k < jobs.size(); ++k) {
        const job& j = jobs[k];
        const hype::scene& sc = scenes[j.scene];
        try {
            const hype::planning_case c = hype::make_case(sc, j.ego, j.step, cfg.layout.history_steps, cfg.layout.future_steps);
            buffer.add(builder.build(c, hype::logged_route(c)), static_cast<std::int32_t>(j.scene));
            ++done;
        } catch (const hype::invalid_argument& e) {
            ++refused;
            std::fprintf(stderr, "%shype_export: %s ego %lld step %d: %s (skipped)\n", bar ? "\n" : "", out.names[j.scene].c_str(),
                         static_cast<long long>(sc.agents[j.ego].id), j.step, e.what());
        }
        try {
            if (buffer.size() >= per_file) out.flush(buffer);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "hype_export: %s\n", e.what());
            return 1;
        }
        if (bar && (k % 8 == 0 || k + 1 == jobs.size())) hype_tools::progress_bar(k + 1, jobs.size(), sc.id);
    }
    try {
        out.flush(buffer);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "hype_export: %s\n", e.what());
        return 1;
    }
    if (bar) std::fprintf(stderr, "\n");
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
