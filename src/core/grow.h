// Internal: filling a scratch vector without allocating on every call.
#pragma once
#include <vector>

namespace vclay {

// v = n copies of value. A vector that must grow takes half as much again, so that scratch
// sized to a box that grows a little from call to call does not allocate each time.
template <class T>
void fit(std::vector<T>& v, std::size_t n, T value) {
  if (n > v.capacity()) {
    std::vector<T>().swap(v);
    v.reserve(n + n / 2);
  }
  v.assign(n, value);
}

}  // namespace vclay
