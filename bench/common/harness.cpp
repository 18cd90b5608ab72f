#include "harness.hpp"

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <thread>

#ifndef DANCECRAFT_BENCH_SOURCE_DIR
#define DANCECRAFT_BENCH_SOURCE_DIR ""
#endif

namespace dancecraft::bench {
namespace {

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) != 0) continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) break;
    const auto begin = line.find_first_not_of(" \t", colon + 1);
    return begin == std::string::npos ? "unknown" : line.substr(begin);
  }
  return "unknown";
}

// At run time rather than at configure time: a build outlives many commits.
std::string source_commit() {
  const std::string dir = DANCECRAFT_BENCH_SOURCE_DIR;
  if (dir.empty()) return "unknown";
  const std::string cmd = "git -C '" + dir + "' rev-parse --short HEAD 2>/dev/null";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  if (!pipe) return "unknown";
  std::array<char, 128> buf{};
  std::string out;
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), pipe.get())) out += buf.data();
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out.empty() ? "unknown" : out;
}

// Debian picks libblas.so.3 with update-alternatives; the link names the one in use.
std::string system_blas() {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/etc/alternatives", ec)) {
    if (e.path().filename().string().rfind("libblas.so.3", 0) != 0) continue;
    const auto target = std::filesystem::read_symlink(e.path(), ec);
    if (ec) continue;
    return target.parent_path().filename().string() + "/" + target.filename().string();
  }
  return "unknown";
}

// Columns are as wide as their text looks: UTF-8 continuation bytes take no room.
std::size_t shown_width(const std::string& s) {
  std::size_t n = 0;
  for (const char c : s) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  return n;
}

}  // namespace

std::string loaded_blas() {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const auto slash = line.find('/');
    if (slash == std::string::npos) continue;
    const std::string path = line.substr(slash);
    if (path.find("libblas.so") != std::string::npos ||
        path.find("libopenblas") != std::string::npos)
      return std::filesystem::path(path).parent_path().filename().string() + "/" +
             std::filesystem::path(path).filename().string();
  }
  return "unknown";
}

Header make_header(std::string bench, unsigned threads) {
  Header h;
  h.bench = std::move(bench);
  h.cpu = cpu_model();
  h.cores = std::thread::hardware_concurrency();
  h.commit = source_commit();
  const std::string loaded = loaded_blas();
  h.blas = loaded != "unknown" ? loaded : system_blas() + " (system default, not loaded)";
  h.threads = threads;
  return h;
}

nlohmann::json to_json(const Header& h) {
  return {{"bench", h.bench},   {"cpu", h.cpu},   {"cores", h.cores},
          {"commit", h.commit}, {"blas", h.blas}, {"threads", h.threads}};
}

void print_header(const Header& h, std::FILE* out) {
  std::fprintf(out, "%s, commit %s\n", h.bench.c_str(), h.commit.c_str());
  std::fprintf(out, "machine: %s, %u cores; threads: %u; BLAS: %s\n\n", h.cpu.c_str(), h.cores,
               h.threads, h.blas.c_str());
  std::fflush(out);
}

Cli::Cli(std::string name, std::string description)
    : app(std::move(description), name), name_(std::move(name)) {
  app.add_flag("--json", json, "print JSON instead of a table");
}

std::optional<int> Cli::parse(int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return std::nullopt;
}

const Header& Cli::start(unsigned threads) {
  header_ = make_header(name_, threads);
  started_ = true;
  if (!json) print_header(header_);
  return header_;
}

void Cli::write_json(nlohmann::json body, int indent) const {
  const nlohmann::json header = to_json(started_ ? header_ : make_header(name_, 1));
  if (body.is_object())
    body["header"] = header;
  else
    body = nlohmann::json{{"header", header}, {"results", std::move(body)}};
  std::cout << body.dump(indent) << "\n";
}

Table& Table::text(std::string header, int min_width) {
  columns_.push_back({std::move(header), -1, min_width, false});
  return *this;
}

Table& Table::number(std::string header, int precision, int min_width) {
  columns_.push_back({std::move(header), std::max(0, precision), min_width, false});
  return *this;
}

Table& Table::bar() {
  columns_.push_back({"|", -1, 1, true});
  return *this;
}

void Table::row(std::vector<Cell> cells) {
  std::vector<Cell> full;
  std::size_t k = 0;
  for (const Column& c : columns_) {
    if (c.bar)
      full.emplace_back(std::string("|"));
    else
      full.push_back(k < cells.size() ? std::move(cells[k++]) : Cell(std::string()));
  }
  rows_.push_back(std::move(full));
}

std::string Table::cell_text(const Column& c, const Cell& v) const {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  const double x = std::get<double>(v);
  std::array<char, 64> buf{};
  std::snprintf(buf.data(), buf.size(), "%.*f", std::max(0, c.precision), x);
  return buf.data();
}

void Table::print(std::FILE* out) const {
  std::vector<std::size_t> width(columns_.size());
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    width[i] =
        std::max(shown_width(columns_[i].header), static_cast<std::size_t>(columns_[i].min_width));
    for (const auto& r : rows_)
      width[i] = std::max(width[i], shown_width(cell_text(columns_[i], r[i])));
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string s;
    for (std::size_t i = 0; i < columns_.size(); ++i) {
      if (i) s += ' ';
      const std::string& t = cells[i];
      const std::string pad(width[i] - std::min(width[i], shown_width(t)), ' ');
      const bool left = columns_[i].precision < 0 && i + 1 < columns_.size();
      s += columns_[i].precision < 0 ? (left ? t + pad : t) : pad + t;
    }
    while (!s.empty() && s.back() == ' ') s.pop_back();
    std::fprintf(out, "%s\n", s.c_str());
  };
  std::vector<std::string> head;
  for (const Column& c : columns_) head.push_back(c.header);
  line(head);
  for (const auto& r : rows_) {
    std::vector<std::string> cells;
    for (std::size_t i = 0; i < columns_.size(); ++i) cells.push_back(cell_text(columns_[i], r[i]));
    line(cells);
  }
}

}  // namespace dancecraft::bench
