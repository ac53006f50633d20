// RGBA8 images, PNG encoding, the contact sheet, and writing files atomically.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace simffd::app {

struct Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgba;  // width·height·4, rows top to bottom
};

// Writes `bytes` to a temporary name next to `path`, then renames it over `path`: a reader
// never sees a truncated file. Throws simffd::Error naming the path on failure.
void write_file_atomic(const std::string& path, std::span<const std::uint8_t> bytes);
void write_file_atomic(const std::string& path, const std::string& text);

std::vector<std::uint8_t> encode_png(const Image& image);
void write_png(const std::string& path, const Image& image);

// Half size, 2×2 box filter (odd edges dropped).
Image downsample2(const Image& image);

// Draws `text` (ASCII, stb_easy_font, ~6 px per character at scale 1) with its top-left
// corner at (x, y), clipped to the image.
// The largest image encode_png accepts, in bytes of its rows (4·width + 1)·height.
inline constexpr std::uint64_t kMaxPngBytes = std::uint64_t(1) << 30;

void draw_text(Image& image, int x, int y, const std::string& text, std::uint32_t rgba, int scale = 1);
// Width of `text` in pixels at scale 1.
int text_width(const std::string& text);
// `text` in the top-left corner on a darkened box (contact-sheet tiles: frame and time);
// the scale is lowered (to 1 at least) until the text fits the image's width.
void label(Image& image, const std::string& text, int scale = 1);

// Tiles in rows of `columns`, separated by `gap` pixels of `background`. All tiles must
// have the same size.
Image contact_sheet(std::span<const Image> tiles, int columns, int gap = 4,
                    std::uint32_t background_rgba = 0xff101010u);

}  // namespace simffd::app
