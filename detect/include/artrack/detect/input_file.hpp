// Reading input files without trusting them: only regular files are opened for reading (a FIFO
// or a device named as an input would block the run for ever, or never end), their size is
// capped, and an image's declared size is read from its header before anything is decoded (a
// 69-byte PNG may declare 60000x60000 pixels: 10 GB).
#pragma once

#include <optional>
#include <opencv2/core.hpp>
#include <string>

namespace artrack::detect {

// Reads the whole of `path` into `bytes` when it is a regular file of at most `max_bytes`.
// It is opened non-blocking and checked on the open descriptor (a FIFO swapped in after a
// check by name is still refused). False and a reason ("not a regular file (a FIFO)", "larger
// than 256 MB") otherwise; the reason does not repeat the path.
bool read_regular_file(const std::string& path, size_t max_bytes, std::string* bytes,
                       std::string* why);

// The width and height the header of a PNG, JPEG, BMP, GIF or binary PNM/PGM/PPM image
// declares; nullopt for other formats or a header too short to say.
std::optional<cv::Size> image_header_size(const std::string& bytes);

// Decodes an image of at most `max_side` pixels a side: its header's size is checked first
// (formats whose header is not read here are decoded, then checked), and a decoder's error or
// an allocation failure is returned as a reason, never thrown. An empty Mat and a reason on
// failure; `out_of_memory` (when given) tells an allocation failure (the machine's: worth a
// retry) from an image that cannot be decoded (the file's).
cv::Mat decode_image_checked(const std::string& bytes, int flags, int max_side, std::string* why,
                             bool* out_of_memory = nullptr);

// Textures are at most this many pixels a side (8192 x 8192 RGBA is 256 MB decoded); a video
// frame at most kMaxFrameSide (the calibration's own limit).
inline constexpr int kMaxTextureSide = 8192;
inline constexpr int kMaxFrameSide = 16384;
// An image file (a texture, a frame of a sequence) is read whole: at most this many bytes.
inline constexpr size_t kMaxImageFileBytes = size_t{256} << 20;

}  // namespace artrack::detect
