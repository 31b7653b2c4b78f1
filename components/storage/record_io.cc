#include "storage/record_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include "storage/crc32c.h"

namespace nrmc {
namespace {

constexpr size_t kMagicBytes = sizeof(kRecordFileMagic) - 1;
constexpr size_t kReadBufferBytes = 64 * 1024;
constexpr size_t kPayloadChunkBytes = 1 << 20;  // growth step, so a lying length cannot allocate 1 GiB up front

void PutU32(char* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}

uint32_t GetU32(const char* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t{static_cast<unsigned char>(p[i])} << (8 * i);
  return v;
}

Status Errno(const std::string& path, const std::string& what, int err) {
  return Status::Io(path + ": " + what + ": " + std::strerror(err));
}

Status ValidateFormat(const std::string& path, std::string_view format) {
  if (format.empty() || format.size() > kMaxFormatNameBytes)
    return Status::InvalidArgument(path + ": format name must have 1.." + std::to_string(kMaxFormatNameBytes) +
                                   " bytes, got " + std::to_string(format.size()));
  return Status::Ok();
}

std::string EncodeFileHeader(std::string_view format) {
  std::string h(kMagicBytes + 4 + format.size() + 8, '\0');
  char* p = h.data();
  std::memcpy(p, kRecordFileMagic, kMagicBytes);
  PutU32(p + kMagicBytes, static_cast<uint32_t>(format.size()));
  std::memcpy(p + kMagicBytes + 4, format.data(), format.size());
  const size_t version_at = kMagicBytes + 4 + format.size();
  PutU32(p + version_at, kRecordFileVersion);
  PutU32(p + version_at + 4, crc32c::Mask(crc32c::Value(std::string_view(h.data(), version_at + 4))));
  return h;
}

// Writes all iovecs, continuing after short writes (a signal or a full disk
// part-way); normally one writev call.
Status WriteAll(int fd, const std::string& path, uint64_t offset, iovec* iov, int count) {
  while (count > 0) {
    const ssize_t n = ::writev(fd, iov, count);
    if (n < 0) {
      if (errno == EINTR) continue;
      return Errno(path, "write at offset " + std::to_string(offset), errno);
    }
    size_t left = static_cast<size_t>(n);
    offset += left;
    while (count > 0 && left >= iov->iov_len) {
      left -= iov->iov_len;
      ++iov;
      --count;
    }
    if (count > 0) {
      iov->iov_base = static_cast<char*>(iov->iov_base) + left;
      iov->iov_len -= left;
    }
  }
  return Status::Ok();
}

}  // namespace

// ---------------------------------------------------------------- RecordWriter

Result<RecordWriter> RecordWriter::Create(const std::string& path, std::string_view format, CreateMode mode) {
  NRMC_RETURN_IF_ERROR(ValidateFormat(path, format));
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | (mode == CreateMode::kExclusive ? O_EXCL : O_TRUNC);
  int fd;
  do fd = ::open(path.c_str(), flags, 0644);
  while (fd < 0 && errno == EINTR);
  if (fd < 0) return Errno(path, "cannot create", errno);
  RecordWriter w(path, fd, 0);
  std::string header = EncodeFileHeader(format);
  iovec iov{header.data(), header.size()};
  Status st = WriteAll(fd, path, 0, &iov, 1);
  if (!st.ok()) return st;
  w.size_ = header.size();
  return w;
}

Result<RecordWriter> RecordWriter::OpenForAppend(const std::string& path, std::string_view format) {
  NRMC_RETURN_IF_ERROR(ValidateFormat(path, format));
  uint64_t end = 0;
  bool torn = false;
  {
    NRMC_ASSIGN_OR_RETURN(RecordReader reader, RecordReader::Open(path, format));
    std::string payload;
    for (;;) {
      NRMC_ASSIGN_OR_RETURN(bool more, reader.Next(&payload));
      if (!more) break;
    }
    end = reader.offset();
    torn = reader.truncated();
  }
  int fd;
  do fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  while (fd < 0 && errno == EINTR);
  if (fd < 0) return Errno(path, "cannot open for appending", errno);
  RecordWriter w(path, fd, end);
  struct stat st {};
  if (::fstat(fd, &st) != 0) return Errno(path, "fstat", errno);
  const uint64_t file_size = static_cast<uint64_t>(st.st_size);
  if (torn) {
    // The reader stopped at `end`: everything after it is a torn record.
    if (::ftruncate(fd, static_cast<off_t>(end)) != 0)
      return Errno(path, "cannot cut the torn record at offset " + std::to_string(end), errno);
    w.truncated_bytes_ = file_size > end ? file_size - end : 0;
  } else if (file_size != end) {
    return Status::FailedPrecondition(path + ": changed while being opened for appending (another writer?)");
  }
  if (::lseek(fd, static_cast<off_t>(end), SEEK_SET) < 0) return Errno(path, "lseek", errno);
  return w;
}

RecordWriter::RecordWriter(RecordWriter&& other) noexcept
    : path_(std::move(other.path_)),
      fd_(std::exchange(other.fd_, -1)),
      size_(other.size_),
      truncated_bytes_(other.truncated_bytes_),
      failed_(std::move(other.failed_)) {}

RecordWriter& RecordWriter::operator=(RecordWriter&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    fd_ = std::exchange(other.fd_, -1);
    size_ = other.size_;
    truncated_bytes_ = other.truncated_bytes_;
    failed_ = std::move(other.failed_);
  }
  return *this;
}

RecordWriter::~RecordWriter() {
  if (fd_ >= 0) ::close(fd_);
}

Status RecordWriter::Append(std::string_view payload) {
  if (!failed_.ok()) return failed_;
  if (fd_ < 0) return Status::FailedPrecondition(path_ + ": append to a closed record file");
  if (payload.size() > kMaxRecordBytes)
    return Status::InvalidArgument(path_ + ": record of " + std::to_string(payload.size()) + " bytes exceeds the " +
                                   std::to_string(kMaxRecordBytes) + "-byte limit");
  char framing[kRecordHeaderBytes];
  PutU32(framing, static_cast<uint32_t>(payload.size()));
  PutU32(framing + 4, crc32c::Mask(crc32c::Value(payload)));
  iovec iov[2] = {{framing, sizeof(framing)}, {const_cast<char*>(payload.data()), payload.size()}};
  Status st = WriteAll(fd_, path_, size_, iov, payload.empty() ? 1 : 2);
  if (!st.ok()) {
    // Cut the partial record so the file stays a valid prefix, and stop:
    // whether that worked or not, later records must not follow a torn one.
    if (::ftruncate(fd_, static_cast<off_t>(size_)) == 0) ::lseek(fd_, static_cast<off_t>(size_), SEEK_SET);
    failed_ = st;
    return st;
  }
  size_ += sizeof(framing) + payload.size();
  return Status::Ok();
}

Status RecordWriter::Sync() {
  if (fd_ < 0) return Status::FailedPrecondition(path_ + ": sync of a closed record file");
  if (::fsync(fd_) != 0) return Errno(path_, "fsync", errno);
  return Status::Ok();
}

Status RecordWriter::Close() {
  if (fd_ < 0) return Status::Ok();
  const int fd = std::exchange(fd_, -1);
  // Linux closes the descriptor even when close reports an error; never retry.
  if (::close(fd) != 0) return Errno(path_, "close", errno);
  return Status::Ok();
}

// ---------------------------------------------------------------- RecordReader

Result<RecordReader> RecordReader::Open(const std::string& path, std::string_view expected_format) {
  int fd;
  do fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    if (errno == ENOENT) return Status::NotFound(path + ": no such file");
    return Errno(path, "cannot open", errno);
  }
  RecordReader r(path, fd);
  NRMC_RETURN_IF_ERROR(r.ReadHeader(expected_format));
  return r;
}

Status RecordReader::ReadHeader(std::string_view expected_format) {
  const auto truncated = [&](size_t have) {
    return Status::InvalidArgument(path_ + ": truncated file header (" + std::to_string(have) + " bytes)");
  };
  std::string header(kMagicBytes + 4, '\0');
  NRMC_ASSIGN_OR_RETURN(size_t n, ReadFull(header.data(), header.size()));
  if (std::memcmp(header.data(), kRecordFileMagic, std::min(n, kMagicBytes)) != 0)
    return Status::InvalidArgument(path_ + ": not a record file (bad magic)");
  if (n < header.size()) return truncated(n);
  const uint32_t name_len = GetU32(header.data() + kMagicBytes);
  if (name_len == 0 || name_len > kMaxFormatNameBytes)
    return Status::InvalidArgument(path_ + ": corrupt file header (format name length " + std::to_string(name_len) + ")");
  const size_t fixed = header.size();
  header.resize(fixed + name_len + 8);
  NRMC_ASSIGN_OR_RETURN(size_t m, ReadFull(header.data() + fixed, name_len + 8));
  if (m < name_len + 8) return truncated(fixed + m);
  const size_t version_at = fixed + name_len;
  const uint32_t stored = crc32c::Unmask(GetU32(header.data() + version_at + 4));
  if (crc32c::Value(std::string_view(header.data(), version_at + 4)) != stored)
    return Status::InvalidArgument(path_ + ": corrupt file header (CRC mismatch)");
  const uint32_t version = GetU32(header.data() + version_at);
  if (version != kRecordFileVersion)
    return Status::InvalidArgument(path_ + ": unsupported record file version " + std::to_string(version) +
                                   " (this reader knows " + std::to_string(kRecordFileVersion) + ")");
  format_.assign(header.data() + fixed, name_len);
  if (format_ != expected_format)
    return Status::InvalidArgument(path_ + ": format \"" + format_ + "\", expected \"" + std::string(expected_format) +
                                   "\"");
  offset_ = header.size();
  return Status::Ok();
}

RecordReader::RecordReader(RecordReader&& other) noexcept
    : path_(std::move(other.path_)),
      fd_(std::exchange(other.fd_, -1)),
      format_(std::move(other.format_)),
      offset_(other.offset_),
      done_(other.done_),
      truncated_(other.truncated_),
      failed_(std::move(other.failed_)),
      warning_(std::move(other.warning_)),
      buffer_(std::move(other.buffer_)),
      buffer_pos_(other.buffer_pos_) {}

RecordReader& RecordReader::operator=(RecordReader&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    fd_ = std::exchange(other.fd_, -1);
    format_ = std::move(other.format_);
    offset_ = other.offset_;
    done_ = other.done_;
    truncated_ = other.truncated_;
    failed_ = std::move(other.failed_);
    warning_ = std::move(other.warning_);
    buffer_ = std::move(other.buffer_);
    buffer_pos_ = other.buffer_pos_;
  }
  return *this;
}

RecordReader::~RecordReader() {
  if (fd_ >= 0) ::close(fd_);
}

Result<size_t> RecordReader::ReadFull(char* dst, size_t n) {
  size_t got = 0;
  while (got < n) {
    if (buffer_pos_ < buffer_.size()) {
      const size_t take = std::min(n - got, buffer_.size() - buffer_pos_);
      std::memcpy(dst + got, buffer_.data() + buffer_pos_, take);
      buffer_pos_ += take;
      got += take;
      continue;
    }
    // Large reads bypass the buffer; small ones refill it.
    const bool direct = n - got >= kReadBufferBytes;
    char* into = dst + got;
    size_t want = n - got;
    if (!direct) {
      buffer_.resize(kReadBufferBytes);
      buffer_pos_ = 0;
      into = buffer_.data();
      want = kReadBufferBytes;
    }
    ssize_t r;
    do r = ::read(fd_, into, want);
    while (r < 0 && errno == EINTR);
    if (r < 0) {
      if (!direct) buffer_.clear();
      return Errno(path_, "read near offset " + std::to_string(offset_), errno);
    }
    if (!direct) buffer_.resize(static_cast<size_t>(r));
    if (r == 0) break;
    if (direct) got += static_cast<size_t>(r);
  }
  return got;
}

Result<size_t> RecordReader::ReadInto(std::string* out, size_t n) {
  size_t got = 0;
  while (got < n) {
    const size_t chunk = std::min(n - got, kPayloadChunkBytes);
    const size_t old = out->size();
    out->resize(old + chunk);
    NRMC_ASSIGN_OR_RETURN(size_t r, ReadFull(out->data() + old, chunk));
    out->resize(old + r);
    got += r;
    if (r < chunk) break;
  }
  return got;
}

Result<bool> RecordReader::Truncated(uint64_t have, uint64_t want) {
  truncated_ = true;
  done_ = true;
  warning_ = path_ + ": truncated record at offset " + std::to_string(offset_) + " (" + std::to_string(have) +
             " bytes of " + std::to_string(want) + ")";
  return false;
}

Result<bool> RecordReader::Next(std::string* payload) {
  if (!failed_.ok()) return failed_;
  if (done_) return false;
  const auto fail = [&](Status st) -> Result<bool> {
    failed_ = std::move(st);
    return failed_;
  };
  char framing[kRecordHeaderBytes];
  auto got = ReadFull(framing, sizeof(framing));
  if (!got.ok()) return fail(got.status());
  if (*got == 0) {
    done_ = true;
    return false;
  }
  if (*got < sizeof(framing)) return Truncated(*got, sizeof(framing));
  const uint32_t length = GetU32(framing);
  const uint32_t crc = crc32c::Unmask(GetU32(framing + 4));
  if (length > kMaxRecordBytes)
    return fail(Status::InvalidArgument(path_ + ": corrupt record at offset " + std::to_string(offset_) + ": length " +
                                        std::to_string(length) + " exceeds the " + std::to_string(kMaxRecordBytes) +
                                        "-byte limit"));
  payload->clear();
  auto body = ReadInto(payload, length);
  if (!body.ok()) return fail(body.status());
  if (*body < length) {
    payload->clear();
    return Truncated(sizeof(framing) + *body, sizeof(framing) + uint64_t{length});
  }
  if (crc32c::Value(*payload) != crc)
    return fail(Status::InvalidArgument(path_ + ": corrupt record at offset " + std::to_string(offset_) +
                                        ": CRC mismatch (length " + std::to_string(length) + ")"));
  offset_ += sizeof(framing) + length;
  return true;
}

}  // namespace nrmc
