// SPDX-License-Identifier: MIT
// JPEG and BMP reading through OpenCV imgcodecs, for the programs that link
// rfcam_drivers_io_cv (the rfcam tool, the tests); see image_io.hpp.
#pragma once

#include <span>

namespace cv {
class Mat;
}

namespace rfcam {

/// cv::imdecode(bytes, flags) without OpenCV's own lines on stderr: its
/// logger is silenced, and what its decoders print to std::cerr themselves
/// (OpenCV 4.x writes "imdecode_(''): can't read header: ..." there for a
/// corrupt BMP) is dropped, so the caller's one error line is the only one.
/// Exceptions (an empty or corrupt buffer) come back as an empty Mat, and so
/// does anything image_size_problem() refuses (only PNG, JPEG and BMP within
/// the limits reach OpenCV's decoders).
cv::Mat quiet_imdecode(std::span<const unsigned char> bytes, int flags);

} // namespace rfcam
