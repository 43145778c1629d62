#pragma once
// Standalone Asio for the link. GCC's -Wnull-dereference flags a pointer that Asio knows to be set
// (scheduler::compensating_work_started); the warning is silenced for Asio's own lines only.

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#endif
#include <asio.hpp>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
