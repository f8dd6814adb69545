// Frame sources: video files (OpenCV/FFmpeg), a single image, a printf-style image sequence
// ("frames/%04d.png") and a directory of images (sorted by name). Frames are counted by
// decoding, never from CAP_PROP_FRAME_COUNT, which is wrong for some files.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

namespace artrack::detect {

enum class ReadStatus {
  frame,    // `frame` holds the next decoded frame (8-bit BGR)
  corrupt,  // the next frame could not be decoded; skip it (the source moves on)
  end,      // no more frames
};

class VideoSource {
 public:
  virtual ~VideoSource() = default;
  // Throws std::bad_alloc when a frame could not be decoded for want of memory (a failure of
  // the run, not a corrupt frame to skip).
  virtual ReadStatus read(cv::Mat& frame) = 0;
  // Frames per second of the input (30 for images and sequences unless the caller sets one).
  virtual double fps() const = 0;
  // How many frames the container claims, for progress estimates only (never for counting);
  // -1 when unknown.
  virtual long frame_count_hint() const { return -1; }
  // Name of the item last read (file name or "frame N"), for error messages.
  virtual std::string current_name() const = 0;
};

// Opens `path`: a directory, a sequence pattern, an image file, or a video file. Null and a
// reason on failure. `sequence_fps` is the rate given to image inputs. A path containing '%'
// that is not an existing file is a sequence pattern: exactly one integer conversion (%d, %i,
// %u, optionally zero-padded to a width of at most 99: %04d) and %% for a literal '%'; any
// other conversion is refused (the path is never used as a printf format). A sequence runs
// from index 0 (or 1) to the first missing file, at most kMaxSequenceFrames files.
inline constexpr long kMaxSequenceFrames = 10'000'000;
std::unique_ptr<VideoSource> open_video_source(const std::string& path, std::string* error,
                                               double sequence_fps = 30.0);

}  // namespace artrack::detect
