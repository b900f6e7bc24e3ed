// One object of type T for each thread that asks for it, made at the
// thread's first get() and destroyed when the thread exits.
//
// The library keeps per-thread buffers this way instead of in thread_local
// objects: glibc registers a thread_local's destructor at the object's first
// use and aborts the process ("failed to register TLS destructor") when that
// allocation fails. Here every failure (the key, the object, the slot) is a
// nullptr that the caller turns into a Status. Objects of the main thread are
// not destroyed at exit (the operating system takes their memory back).
#pragma once

#if defined(__unix__) || defined(__APPLE__)
#include <pthread.h>
#endif

#include <memory>
#include <new>

namespace vhx {
namespace detail {

template <class T>
class ThreadSlot {
 public:
#if defined(__unix__) || defined(__APPLE__)
  ThreadSlot() noexcept : ok_(pthread_key_create(&key_, &destroy) == 0) {}
  // The key lives as long as the process: deleting it would strand the
  // objects of threads still running.
  ~ThreadSlot() = default;

  ThreadSlot(const ThreadSlot&) = delete;
  ThreadSlot& operator=(const ThreadSlot&) = delete;

  // This thread's object, made now if it has none; nullptr where it cannot
  // be made (T's constructor threw, or the key or the slot failed).
  T* get() noexcept {
    if (!ok_) return nullptr;
    if (void* p = pthread_getspecific(key_)) return static_cast<T*>(p);
    T* t = nullptr;
    try {
      t = new T();
    } catch (...) {
      return nullptr;
    }
    if (pthread_setspecific(key_, t) != 0) {
      delete t;
      return nullptr;
    }
    return t;
  }

  // This thread's object, or nullptr where it has none yet (makes nothing).
  T* peek() const noexcept { return ok_ ? static_cast<T*>(pthread_getspecific(key_)) : nullptr; }

 private:
  static void destroy(void* p) noexcept { delete static_cast<T*>(p); }

  pthread_key_t key_{};
  bool ok_ = false;
#else
  // Elsewhere a thread_local pointer (no POSIX keys there, so the abort
  // that the keys avoid is not ruled out).
  T* get() noexcept {
    std::unique_ptr<T>& p = slot();
    if (!p) {
      try {
        p.reset(new T());
      } catch (...) {
        return nullptr;
      }
    }
    return p.get();
  }
  T* peek() const noexcept { return slot().get(); }

 private:
  static std::unique_ptr<T>& slot() noexcept {
    thread_local std::unique_ptr<T> p;  // vhx-lint: thread_local allowed
    return p;
  }
#endif
};

}  // namespace detail
}  // namespace vhx
