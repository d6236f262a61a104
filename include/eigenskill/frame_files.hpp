// eigenskill/frame_files.hpp — one frame from image files (or their bytes), checked against what a
// model takes before a pixel is decoded: the count first, then each header's size and channels
// (review 2: eight paths to an 8192×8192 PNG once took 1.6 GB before the count was checked).
#pragma once

#include "eigenskill/export.hpp"

#include <cstdint>
#include <string>
#include <vector>

#include "eigenskill/frame.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill {

// The image files of one frame for model m. A wrong count throws OptionError ("the model takes N
// image(s) per frame"); a file that cannot be read or decoded, ImageError. A header of another size
// or colour than the model takes sets frame.status (the frame is bad_input) and returns the reason,
// naming both sizes; else "" with frame.images filled.
EIGENSKILL_EXPORT std::string read_frame_images(const SkillModel& m, const std::vector<std::string>& paths, Frame& frame);
// The same for image files held in memory, each named for messages.
EIGENSKILL_EXPORT std::string decode_frame_images(const SkillModel& m, const std::vector<std::vector<std::uint8_t>>& files,
                                const std::vector<std::string>& names, Frame& frame);

}  // namespace eigenskill
