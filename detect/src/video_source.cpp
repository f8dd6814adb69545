#include "artrack/detect/video_source.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <vector>

namespace artrack::detect {

namespace {

namespace fs = std::filesystem;

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff" || ext == ".pgm" || ext == ".ppm";
}

void to_bgr(cv::Mat& frame) {
  if (frame.channels() == 1) cv::cvtColor(frame, frame, cv::COLOR_GRAY2BGR);
  if (frame.channels() == 4) cv::cvtColor(frame, frame, cv::COLOR_BGRA2BGR);
}

class ImageListSource final : public VideoSource {
 public:
  ImageListSource(std::vector<std::string> files, double fps)
      : files_(std::move(files)), fps_(fps) {}
  ReadStatus read(cv::Mat& frame) override {
    if (next_ >= files_.size()) return ReadStatus::end;
    current_ = files_[next_++];
    frame = cv::imread(current_, cv::IMREAD_COLOR);
    if (frame.empty()) return ReadStatus::corrupt;
    to_bgr(frame);
    return ReadStatus::frame;
  }
  double fps() const override { return fps_; }
  long frame_count_hint() const override { return static_cast<long>(files_.size()); }
  std::string current_name() const override { return current_; }

 private:
  std::vector<std::string> files_;
  size_t next_ = 0;
  double fps_;
  std::string current_;
};

class VideoFileSource final : public VideoSource {
 public:
  VideoFileSource(std::unique_ptr<cv::VideoCapture> capture, std::string path)
      : capture_(std::move(capture)), path_(std::move(path)) {
    fps_ = capture_->get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0 && fps_ < 1000)) fps_ = 30.0;
  }
  ReadStatus read(cv::Mat& frame) override {
    ++index_;
    // grab() fails at the end of the stream; a packet that grabs but does not decode is a
    // corrupt frame, skipped.
    if (!capture_->grab()) return ReadStatus::end;
    if (!capture_->retrieve(frame) || frame.empty()) return ReadStatus::corrupt;
    to_bgr(frame);
    return ReadStatus::frame;
  }
  double fps() const override { return fps_; }
  long frame_count_hint() const override {
    const double n = capture_->get(cv::CAP_PROP_FRAME_COUNT);
    return n > 0 ? static_cast<long>(n) : -1;
  }
  std::string current_name() const override {
    return path_ + " frame " + std::to_string(index_ - 1);
  }

 private:
  std::unique_ptr<cv::VideoCapture> capture_;
  std::string path_;
  double fps_ = 30.0;
  long index_ = 0;
};

}  // namespace

std::unique_ptr<VideoSource> open_video_source(const std::string& path, std::string* error,
                                               double sequence_fps) {
  auto fail = [&](const std::string& why) -> std::unique_ptr<VideoSource> {
    if (error) *error = path + ": " + why;
    return nullptr;
  };
  std::error_code ec;
  if (path.find('%') != std::string::npos) {
    // printf-style sequence: frames from index 0 (or 1) until the first missing file.
    std::vector<std::string> files;
    char buffer[4096];
    for (int start : {0, 1}) {
      for (int i = start;; ++i) {
        std::snprintf(buffer, sizeof buffer, path.c_str(), i);
        if (!fs::exists(buffer, ec)) break;
        files.emplace_back(buffer);
      }
      if (!files.empty()) break;
    }
    if (files.empty()) return fail("no file matches the sequence pattern (from index 0 or 1)");
    return std::make_unique<ImageListSource>(std::move(files), sequence_fps);
  }
  if (!fs::exists(path, ec)) return fail("no such file or directory");
  if (fs::is_directory(path, ec)) {
    std::vector<std::string> files;
    for (const auto& entry : fs::directory_iterator(path, ec))
      if (entry.is_regular_file() && is_image_file(entry.path())) files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    if (files.empty()) return fail("directory holds no image files");
    return std::make_unique<ImageListSource>(std::move(files), sequence_fps);
  }
  if (is_image_file(path)) {
    if (cv::imread(path, cv::IMREAD_UNCHANGED).empty()) return fail("cannot decode the image");
    return std::make_unique<ImageListSource>(std::vector<std::string>{path}, sequence_fps);
  }
  auto capture = std::make_unique<cv::VideoCapture>(path, cv::CAP_FFMPEG);
  if (!capture->isOpened()) return fail("cannot open as a video (not a video file, or corrupt)");
  return std::make_unique<VideoFileSource>(std::move(capture), path);
}

}  // namespace artrack::detect
