// A read-only view of consecutive samples in a vector someone else owns (the sensor log's IMU
// stream, say): what a consumer that only reads a stretch of a stream takes instead of a copy.
// The view is valid while the vector is neither destroyed nor resized.
#pragma once

#include <cstddef>
#include <vector>

namespace fusemap {

template <class T>
class SampleSpan {
 public:
  SampleSpan() = default;
  SampleSpan(const T* first, const T* last) : first_(first), last_(last) {}
  /// The whole vector (implicit, so that a vector can be passed where a span is taken).
  SampleSpan(const std::vector<T>& v)  // NOLINT(google-explicit-constructor)
      : first_(v.data()), last_(v.data() + v.size()) {}

  const T* begin() const { return first_; }
  const T* end() const { return last_; }
  size_t size() const { return static_cast<size_t>(last_ - first_); }
  bool empty() const { return first_ == last_; }
  const T& operator[](size_t i) const { return first_[i]; }
  const T& front() const { return *first_; }
  const T& back() const { return *(last_ - 1); }
  /// A copy of the viewed samples (for a consumer that keeps them).
  std::vector<T> ToVector() const { return std::vector<T>(first_, last_); }

 private:
  const T* first_ = nullptr;
  const T* last_ = nullptr;
};

}  // namespace fusemap
