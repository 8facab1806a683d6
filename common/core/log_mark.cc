#include "common/core/log_mark.h"

namespace grace {
namespace {

thread_local std::string current_mark;

}  // namespace

ScopedLogMark::ScopedLogMark(std::string_view mark) : previous_(std::move(current_mark)) { current_mark.assign(mark); }

ScopedLogMark::~ScopedLogMark() { current_mark = std::move(previous_); }

std::string_view CurrentLogMark() { return current_mark; }

}  // namespace grace
