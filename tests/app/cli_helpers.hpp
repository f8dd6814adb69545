// Helpers shared by the CLI test files: run the real executable in a folder, make fresh
// folders, write frames of the bundled sample, read CSV files and count video frames.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "run_shell.hpp"

namespace artrack::testing::cli {

namespace fs = std::filesystem;
inline const std::string kData = ARTRACK_DATA_DIR;

using CliRun = artrack::testing::ShellResult;

inline CliRun run_in(const fs::path& cwd, const std::string& args) {
  return artrack::testing::run_shell("cd '" + cwd.string() + "' && " + ARTRACK_EXECUTABLE + " " +
                                     args + " 2>&1");
}

inline fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("artrack_overlay_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

inline int count_frames(const std::string& path, cv::Size* size = nullptr, double* fps = nullptr) {
  cv::VideoCapture capture(path, cv::CAP_FFMPEG);
  if (!capture.isOpened()) return -1;
  if (fps) *fps = capture.get(cv::CAP_PROP_FPS);
  int n = 0;
  cv::Mat frame;
  while (capture.read(frame)) {
    if (size) *size = frame.size();
    ++n;
  }
  return n;
}

// The bundled sample's first `count` frames as dir/frames/0000.png ..., each passed through
// `edit(index, frame)` first; `edit` returns false to write garbage instead of an image.
template <typename Edit>
void write_sample_frames(const fs::path& dir, int count, Edit edit) {
  fs::create_directories(dir / "frames");
  cv::VideoCapture capture(kData + "/sample/sample.mp4", cv::CAP_FFMPEG);
  cv::Mat frame;
  for (int i = 0; i < count && capture.read(frame); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "frames/%04d.png", i);
    if (edit(i, frame))
      cv::imwrite((dir / name).string(), frame);
    else
      std::ofstream(dir / name) << "truncated";
  }
}

inline std::vector<std::vector<std::string>> read_csv(const fs::path& path) {
  std::ifstream file(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(file, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    rows.push_back(cells);
  }
  return rows;
}

}  // namespace artrack::testing::cli
