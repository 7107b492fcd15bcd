// The .vdb validator (src/io/vdb_check.cpp) and the document loader on hostile files: a saved
// document passes; every truncation, absurd counts, lengths, offsets and sizes, a "10 GB
// grid" and flipped bytes give an error naming the file and the byte — never a crash — and
// `vclay mesh` exits 2 on them with bounded memory; files that pass the structure check but
// hold bad values (NaN or negative densities, wrong grid types, mismatched sizes) are refused
// by the loader.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "io/vdb_check.h"
#include "run_vclay.h"
#include "temp_dir.h"
#include "vclay/document.h"
#include "vclay/scene.h"

namespace vclay {
namespace {

using Bytes = std::vector<std::uint8_t>;

// A small document: a ball with a colour, an extra channel "xensity" (named like "density",
// so the two grids can be swapped byte for byte) holding `extra` in the clay cells.
State small_state(float extra) {
  Result<Scene> r = parse_scene(R"({"grid": {"size": [12, 10, 9]},
    "channels": [{"name": "xensity", "default": 0.25}],
    "clay": [{"shape": "sphere", "center": [6, 5, 4.5], "radius": 3.2, "colour": [0.2, 0.5, 0.7], "fluidity": 0.3}]})",
                                "small.json");
  State s = build_state(std::get<Scene>(r));
  const int x = s.channel("xensity")->first;
  for (std::size_t c = 0; c < s.density.size(); ++c)
    if (s.density[c] > 0.0f) s.props[x][c] = extra;
  return s;
}

Bytes read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const std::string& path, const Bytes& b) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

Bytes saved(const test::TempDir& dir, const State& s) {
  EXPECT_EQ(save_document(s, dir / "doc.vdb"), "");
  return read_bytes(dir / "doc.vdb");
}

// Offset of the first occurrence of `text` at or after `from`.
std::size_t find(const Bytes& b, const std::string& text, std::size_t from = 0) {
  auto it = std::search(b.begin() + std::ptrdiff_t(from), b.end(), text.begin(), text.end());
  EXPECT_NE(it, b.end()) << text;
  return std::size_t(it - b.begin());
}

template <class T>
void put(Bytes& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof v);
}

template <class T>
T get(const Bytes& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof v);
  return v;
}

std::variant<VdbSummary, VdbProblem> check(const Bytes& b) { return check_vdb(b.data(), b.size()); }

// The problem check_vdb reports, or a failure when it accepts the bytes.
VdbProblem problem(const Bytes& b) {
  auto r = check(b);
  if (std::holds_alternative<VdbSummary>(r)) {
    ADD_FAILURE() << "accepted";
    return {};
  }
  return std::get<VdbProblem>(r);
}

// load_document's error, or a failure when it loads.
InputError load_error(const std::string& path) {
  Result<State> r = load_document(path);
  if (std::holds_alternative<State>(r)) {
    ADD_FAILURE() << path << " loaded";
    return {};
  }
  return std::get<InputError>(r);
}

TEST(VdbCheck, SavedDocumentsPass) {
  test::TempDir dir;
  const Bytes b = saved(dir, small_state(0.5f));
  auto r = check(b);
  ASSERT_TRUE(std::holds_alternative<VdbSummary>(r)) << std::get<VdbProblem>(r).offset << ": " << std::get<VdbProblem>(r).message;
  const VdbSummary& s = std::get<VdbSummary>(r);
  EXPECT_EQ(s.file_version, 224u);
  ASSERT_EQ(s.grids.size(), 4u);
  const char* names[] = {"density", "fluidity", "colour", "xensity"};
  for (int g = 0; g < 4; ++g) EXPECT_EQ(s.grids[g].name, names[g]);
  EXPECT_EQ(s.grids[0].type, "Tree_float_5_4_3");
  EXPECT_EQ(s.grids[2].type, "Tree_vec3s_5_4_3");
  // a 12×10×9 grid fits in 2×2×2 leaves; each grid has all its leaves
  for (const VdbGridInfo& g : s.grids) {
    EXPECT_GE(g.leaves, 1u);
    EXPECT_LE(g.leaves, 8u);
    EXPECT_EQ(g.leaves, s.grids[0].leaves);
  }
  // the dense state (12·10·9 cells × 6 components) and one node chain per grid, no more
  EXPECT_GT(s.load_bytes, 1080u * 24);
  EXPECT_LT(s.load_bytes, 4u * (32768 * 8 + 4096 * 8 + 8 * 512 * 12 + 20000) + 1080 * 32);
  EXPECT_EQ(check_vdb_file(dir / "doc.vdb"), std::nullopt);
  EXPECT_TRUE(std::holds_alternative<State>(load_document(dir / "doc.vdb")));
}

TEST(VdbCheck, EveryTruncationIsAnError) {
  test::TempDir dir;
  const Bytes b = saved(dir, small_state(0.5f));
  int n = 0;
  for (std::size_t size = 0; size < b.size(); size += (size < 1200 ? 1 : 37)) {
    const Bytes cut(b.begin(), b.begin() + std::ptrdiff_t(size));
    const VdbProblem p = problem(cut);
    EXPECT_LE(p.offset, size) << size;
    EXPECT_FALSE(p.message.empty());
    ++n;
  }
  EXPECT_GT(n, 1500);
  // through the loader, with the file and the byte in the message
  for (std::size_t size : {std::size_t(5), std::size_t(60), std::size_t(400), b.size() / 2, b.size() - 1}) {
    write_bytes(dir / "cut.vdb", Bytes(b.begin(), b.begin() + std::ptrdiff_t(size)));
    const InputError e = load_error(dir / "cut.vdb");
    EXPECT_EQ(e.file, dir / "cut.vdb");
    EXPECT_FALSE(e.message.empty());
    if (size >= 8) {
      EXPECT_EQ(e.where.rfind("byte ", 0), 0u) << e.text();
    }
  }
}

// bytes appended after the last grid (a joined or damaged file; found by fuzz_vdb) are refused
// at the byte where the last grid ended
TEST(VdbCheck, BytesAfterTheLastGridAreAnError) {
  test::TempDir dir;
  const Bytes b = saved(dir, small_state(0.5f));
  for (std::size_t extra : {std::size_t(1), std::size_t(7), std::size_t(4096)}) {
    Bytes joined = b;
    joined.insert(joined.end(), extra, std::uint8_t('x'));
    const VdbProblem p = problem(joined);
    EXPECT_EQ(p.offset, b.size()) << extra;
    EXPECT_NE(p.message.find(std::to_string(extra) + " bytes after the last grid"), std::string::npos) << p.message;
  }
}

TEST(VdbCheck, AbsurdCountsLengthsAndOffsets) {
  test::TempDir dir;
  const Bytes b = saved(dir, small_state(0.5f));
  struct Case {
    const char* what;
    std::size_t at;
    std::int64_t value;
    int bytes;
    const char* fragment;
  };
  const std::size_t meta_count = 8 + 4 + 8 + 1 + 36;  // after magic, version, library version, flag, UUID
  const std::size_t density = find(b, "density") - 4;  // its descriptor: the name's length field
  const std::size_t grid_count = density - 4;
  const std::size_t type_len = density + 4 + 7;
  const std::size_t offsets = type_len + 4 + 16 + 4;  // after the type and the empty instance parent
  const std::size_t grid_pos = std::size_t(get<std::int64_t>(b, offsets));
  const std::size_t block_pos = std::size_t(get<std::int64_t>(b, offsets + 8));
  const std::size_t transform = find(b, "UniformScaleTranslateMap", grid_pos) - 4;
  const std::size_t root = transform + 4 + 24 + 18 * 8 + 4;  // after the transform and the buffer count
  ASSERT_EQ(get<std::int32_t>(b, grid_count), 4);
  ASSERT_EQ(get<std::uint32_t>(b, meta_count), 8u);  // the vclay_ entries
  const Case cases[] = {
      {"magic", 0, 0x12345678, 8, "not an OpenVDB file"},
      {"version", 8, 300, 4, "file format version 300"},
      {"old version", 8, 150, 4, "file format version 150"},
      {"library", 12, 12345, 4, "library version"},
      {"offsets flag", 20, 0, 1, "grid offsets flag 0"},
      {"uuid", 21 + 8, 'x', 1, "UUID"},
      {"metadata count", meta_count, 0x7fffffff, 4, "entries"},
      {"metadata name length", meta_count + 4, 0xfffffff0, 4, "length 4294967280"},
      {"metadata type length", meta_count + 4 + 4 + 11, 1 << 30, 4, "length 1073741824"},
      {"metadata size", meta_count + 4 + 4 + 11 + 4 + 6, 4, 4, "a double of 4 bytes"},
      {"grid count", grid_count, 0x7fffffff, 4, "grid count 2147483647"},
      {"negative grid count", grid_count, -1, 4, "grid count -1"},
      {"grid name length", density, 0x7ffffff0, 4, "length 2147483632"},
      {"grid type", type_len + 4 + 5, 'q', 1, "type 'Tree_qloat_5_4_3'"},
      {"grid offset", offsets, std::int64_t(1) << 40, 8, "offsets"},
      {"block offset past the end", offsets + 8, std::int64_t(b.size()) + 100, 8, "offsets"},
      {"end before block", offsets + 16, std::int64_t(block_pos) - 1, 8, "offsets"},
      {"compression", grid_pos, 99, 4, "compression flags 99"},
      {"grid metadata count", grid_pos + 4, 0x40000000, 4, "entries"},
      {"transform type", transform + 4, 'X', 1, "transform 'XniformScaleTranslateMap'"},
      {"transform NaN", transform + 4 + 24, 0x7ff8000000000000LL, 8, "non-finite"},
      {"buffer count", root - 4, 7, 4, "7 buffers per node"},
      {"root tiles", root + 4, 0x7fffffff, 4, "root tiles"},
      {"root children", root + 8, 0x10000000, 4, "root children"},
      {"child origin", root + 12, 17, 4, "multiples of 4096"},
      {"node values flag", root + 12 + 12 + 8192, 42, 1, "compression flag 42"},
      {"node values chunk", root + 12 + 12 + 8192 + 1, std::int64_t(1) << 50, 8, "bytes expected"},
      {"raw chunk size", root + 12 + 12 + 8192 + 1, -1000, 8, "uncompressed chunk of 1000 bytes"},
  };
  ASSERT_EQ(get<std::uint32_t>(b, root + 8), 1u);  // one root child
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    Bytes bad = b;
    ASSERT_LE(c.at + std::size_t(c.bytes), bad.size());
    std::memcpy(bad.data() + c.at, &c.value, std::size_t(c.bytes));
    const VdbProblem p = problem(bad);
    EXPECT_NE(p.message.find(c.fragment), std::string::npos) << "byte " << p.offset << ": " << p.message;
    EXPECT_LE(p.offset, c.at + std::size_t(c.bytes) + 16) << p.message;
    write_bytes(dir / "bad.vdb", bad);
    const InputError e = load_error(dir / "bad.vdb");
    EXPECT_EQ(e.where, "byte " + std::to_string(p.offset));
    EXPECT_EQ(e.message, p.message);
  }
}

TEST(VdbCheck, ATenGigabyteGridIsRefusedBeforeAllocating) {
  test::TempDir dir;
  Bytes b = saved(dir, small_state(0.5f));
  const std::size_t size = find(b, "vclay_grid_size") + 15 + 4 + 5 + 4;  // name, type "vec3i", size
  ASSERT_EQ(get<std::int32_t>(b, size), 12);
  // 1200 × 1200 × 300 cells × 6 float channels (and a word of bookkeeping): 12 GB
  put<std::int32_t>(b, size, 1200);
  put<std::int32_t>(b, size + 4, 1200);
  put<std::int32_t>(b, size + 8, 300);
  const VdbProblem p = problem(b);
  EXPECT_NE(p.message.find("would need 11.27 GiB of memory (expected at most 4.00 GiB)"), std::string::npos) << p.message;
  EXPECT_EQ(p.offset, size);
  // within the limit the loader's own rules apply (at most 512 cells per axis)
  put<std::int32_t>(b, size, 600);
  put<std::int32_t>(b, size + 4, 600);
  put<std::int32_t>(b, size + 8, 10);
  EXPECT_TRUE(std::holds_alternative<VdbSummary>(check(b)));
  write_bytes(dir / "wide.vdb", b);
  EXPECT_NE(load_error(dir / "wide.vdb").message.find("absurd grid size 600×600×10"), std::string::npos);
  // a lower limit refuses the small document too
  const Bytes ok = read_bytes(dir / "doc.vdb");
  auto low = check_vdb(ok.data(), ok.size(), 1000);
  ASSERT_TRUE(std::holds_alternative<VdbProblem>(low));
  EXPECT_NE(std::get<VdbProblem>(low).message.find("expected at most 0.00 GiB"), std::string::npos);
}

TEST(VdbCheck, FlippedBytesNeverCrashTheLoader) {
  test::TempDir dir;
  const Bytes b = saved(dir, small_state(0.5f));
  int refused_by_check = 0, refused_by_loader = 0, loaded = 0;
  for (std::size_t at = 0; at < b.size(); at += (at < 1500 ? 7 : 89)) {  // dense in the header and metadata
    Bytes bad = b;
    bad[at] ^= std::uint8_t(0x5a + at % 7);
    write_bytes(dir / "flip.vdb", bad);
    const bool passes = std::holds_alternative<VdbSummary>(check(bad));
    Result<State> r = load_document(dir / "flip.vdb");
    if (!passes) {
      ++refused_by_check;
      ASSERT_TRUE(std::holds_alternative<InputError>(r)) << at;
    } else if (std::holds_alternative<InputError>(r)) {
      ++refused_by_loader;
      EXPECT_EQ(std::get<InputError>(r).file, dir / "flip.vdb");
    } else {
      ++loaded;  // a flip in a value, a UUID digit or a metadata value the loader does not read
      const State& s = std::get<State>(r);
      for (float v : s.density) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f && v <= 2.0f) << at;
    }
  }
  EXPECT_GT(refused_by_check, 200);
  EXPECT_GT(refused_by_loader + loaded, 0);
}

// Documents whose structure is sound but whose contents are not vclay's.
TEST(VdbCheck, BadValuesPassTheCheckAndTheLoaderRefusesThem) {
  test::TempDir dir;
  // swaps the grids "density" and "xensity" (the extra channel) in every name
  auto swap_density = [](Bytes b) {
    for (std::size_t at = 0; at + 7 <= b.size(); ++at) {
      if (std::memcmp(&b[at], "density", 7) == 0) b[at] = 'x';
      else if (std::memcmp(&b[at], "xensity", 7) == 0) b[at] = 'd';
    }
    return b;
  };
  struct Case {
    const char* what;
    float extra;
    const char* fragment;
  };
  const Case cases[] = {{"NaN density", NAN, "non-finite"},
                        {"infinite density", INFINITY, "non-finite"},
                        {"negative density", -0.5f, "negative density"},
                        {"density past capacity", 7.5f, "density above 2"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const Bytes b = swap_density(saved(dir, small_state(c.extra)));
    EXPECT_TRUE(std::holds_alternative<VdbSummary>(check(b)));
    write_bytes(dir / "bad.vdb", b);
    const InputError e = load_error(dir / "bad.vdb");
    EXPECT_NE(e.message.find(c.fragment), std::string::npos) << e.text();
  }
  const Bytes b = saved(dir, small_state(0.5f));
  {  // a float grid declared as int32: same layout, wrong type for vclay
    Bytes bad = b;
    const std::size_t t = find(bad, "Tree_float_5_4_3", find(bad, "fluidity"));
    std::memcpy(&bad[t], "Tree_int32_5_4_3", 16);
    EXPECT_TRUE(std::holds_alternative<VdbSummary>(check(bad)));
    write_bytes(dir / "type.vdb", bad);
    EXPECT_NE(load_error(dir / "type.vdb").message.find("grid 'fluidity' is not of type Tree_float_5_4_3"), std::string::npos);
  }
  {  // a grid size smaller than the clay's extent
    Bytes bad = b;
    const std::size_t size = find(bad, "vclay_grid_size") + 15 + 4 + 5 + 4;
    put<std::int32_t>(bad, size, 4);
    EXPECT_TRUE(std::holds_alternative<VdbSummary>(check(bad)));
    write_bytes(dir / "size.vdb", bad);
    EXPECT_NE(load_error(dir / "size.vdb").message.find("active values outside the cell grid"), std::string::npos);
  }
  {  // mass accounting that is not a number
    Bytes bad = b;
    const std::size_t added = find(bad, "vclay_added") + 11 + 4 + 6 + 4;
    put<double>(bad, added, NAN);
    const VdbProblem p = problem(bad);
    EXPECT_NE(p.message.find("metadata 'vclay_added': a non-finite number"), std::string::npos) << p.message;
  }
}

TEST(VdbCheck, MeshCommandExitsTwoWithBoundedMemory) {
  test::TempDir dir;
  const Bytes b = saved(dir, small_state(0.5f));
  std::vector<std::string> files;
  auto add = [&](const std::string& name, const Bytes& bytes) {
    write_bytes(dir / name, bytes);
    files.push_back(dir / name);
  };
  add("truncated.vdb", Bytes(b.begin(), b.begin() + std::ptrdiff_t(b.size() * 2 / 3)));
  Bytes huge = b;
  put<std::int32_t>(huge, find(b, "density") - 8, 0x7fffffff);  // grid count
  add("grids.vdb", huge);
  Bytes big = b;
  const std::size_t size = find(b, "vclay_grid_size") + 15 + 4 + 5 + 4;
  for (int a = 0; a < 3; ++a) put<std::int32_t>(big, size + 4 * std::size_t(a), 2000);
  add("ten_gb.vdb", big);
  Bytes name = b;
  put<std::uint32_t>(name, find(b, "density") - 4, 0xfffffff0u);  // grid name length
  add("name.vdb", name);
  for (const std::string& f : files) {
    // the child's peak resident memory, by Python's resource module
    const test::Outcome r =
        test::vclay(dir, "mesh '" + f + "' -o '" + (dir / "x.ply") + "'");
    EXPECT_EQ(r.status, 2) << f << ": " << r.err;
    EXPECT_NE(r.err.find(f + ": byte "), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.ply"));
    const std::string cmd = "/usr/bin/python3 -c \"import resource, subprocess, sys; subprocess.run(sys.argv[1:], "
                            "stderr=subprocess.DEVNULL); print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\" '" +
                            std::string(VCLAY_BINARY) + "' mesh '" + f + "' -o '" + (dir / "x.ply") + "' >'" + (dir / "rss.txt") + "'";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    const long kib = std::stol(test::read_text(dir / "rss.txt"));
    EXPECT_LT(kib, 400 * 1024) << f;  // far below what the file's sizes ask for (GBs)
  }
}

}  // namespace
}  // namespace vclay
