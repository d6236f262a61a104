// A frame from image files, checked against the model before any pixel is decoded (frame_files.hpp).
#include "eigenskill/frame_files.hpp"

#include "eigenskill/image.hpp"

namespace eigenskill {

namespace {
// Each image of a frame from `get(i, want, found)`: nullopt when its header states another shape.
template <typename Get>
std::string frame_images(const SkillModel& m, std::size_t count, const std::vector<std::string>& names, Frame& frame, Get get) {
  const auto& shapes = m.preprocessor().input_shapes();
  if (count != m.image_columns().size() || count != shapes.size())
    throw Error("the model takes " + std::to_string(m.image_columns().size()) + " image(s) per frame, got " +
                     std::to_string(count));
  frame.images.clear();
  for (std::size_t i = 0; i < count; ++i) {
    const ImageShape want{shapes[i][0], shapes[i][1], shapes[i][2]};
    ImageShape found;
    auto img = get(i, want, found);
    if (!img) {
      frame.images.clear();
      frame.status = found.width == want.width && found.height == want.height ? PatternStatus::wrong_channels
                                                                                : PatternStatus::wrong_size;
      return "image '" + names[i] + "' is " + to_string(found) + "; the model takes " + to_string(want) + " (column '" +
             m.image_columns()[i] + "', as the training images were)";
    }
    frame.images.push_back(std::move(*img));
  }
  return "";
}
}  // namespace

std::string read_frame_images(const SkillModel& m, const std::vector<std::string>& paths, Frame& frame) {
  return frame_images(m, paths.size(), paths, frame, [&](std::size_t i, const ImageShape& want, ImageShape& found) {
    return read_image(paths[i], want, found);
  });
}

std::string decode_frame_images(const SkillModel& m, const std::vector<std::vector<std::uint8_t>>& files,
                                const std::vector<std::string>& names, Frame& frame) {
  return frame_images(m, files.size(), names, frame, [&](std::size_t i, const ImageShape& want, ImageShape& found) {
    return decode_image(files[i], names[i], want, found);
  });
}

}  // namespace eigenskill
