// The cache of finished runs' read answers: read once, errors not kept, deleted runs
// forgotten, the least recently used evicted past the budget, concurrent first requests served
// by one read.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "app/response_cache.hpp"

namespace nscd::app {
namespace {

http::Response answer(int status, std::string body) {
  http::Response response;
  response.status = status;
  response.body = std::move(body);
  return response;
}

TEST(ResponseCache, ReadsAnAnswerOnceAndServesItFromMemory) {
  ResponseCache cache;
  int reads = 0;
  auto read = [&] {
    ++reads;
    return answer(200, "series of a");
  };
  EXPECT_EQ(cache.get("a", "series?every=1", read).body, "series of a");
  EXPECT_EQ(cache.get("a", "series?every=1", read).body, "series of a");
  EXPECT_EQ(reads, 1);
  cache.get("a", "series?every=2", read);  // another query is another answer
  EXPECT_EQ(reads, 2);
}

TEST(ResponseCache, AnErrorIsReadAgainNextTime) {
  ResponseCache cache;
  int reads = 0;
  auto failing = [&] {
    ++reads;
    return answer(500, "the run file: cannot open");
  };
  EXPECT_EQ(cache.get("a", "series", failing).status, 500);
  EXPECT_EQ(cache.get("a", "series", failing).status, 500);
  EXPECT_EQ(reads, 2);
  EXPECT_EQ(cache.bytes(), 0u);
}

TEST(ResponseCache, ADeletedRunIsForgotten) {
  ResponseCache cache;
  int reads = 0;
  auto read = [&] {
    ++reads;
    return answer(200, "x");
  };
  cache.get("a", "series", read);
  cache.get("a", "network", read);
  cache.erase("a");
  EXPECT_EQ(cache.bytes(), 0u);
  cache.get("a", "series", read);
  EXPECT_EQ(reads, 3);
}

TEST(ResponseCache, EvictsTheLeastRecentlyUsedPastItsBudget) {
  ResponseCache cache(400);  // room for three answers of 100 bytes and their keys
  int reads = 0;
  auto read = [&] {
    ++reads;
    return answer(200, std::string(100, 'x'));
  };
  cache.get("a", "k", read);
  cache.get("b", "k", read);
  cache.get("c", "k", read);
  cache.get("a", "k", read);  // a is now the most recently used
  EXPECT_EQ(reads, 3);
  cache.get("d", "k", read);  // over budget: b goes
  EXPECT_EQ(reads, 4);
  EXPECT_LE(cache.bytes(), 400u);
  cache.get("a", "k", read);
  cache.get("c", "k", read);
  EXPECT_EQ(reads, 4);
  cache.get("b", "k", read);
  EXPECT_EQ(reads, 5);
}

TEST(ResponseCache, ConcurrentFirstRequestsWaitForOneRead) {
  ResponseCache cache;
  std::atomic<int> reads = 0;
  auto slow_read = [&] {
    ++reads;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    return answer(200, "network of a");
  };
  std::vector<std::thread> clients;
  clients.reserve(8);
  std::atomic<int> right = 0;
  for (int i = 0; i < 8; ++i) {
    clients.emplace_back([&] {
      if (cache.get("a", "network", slow_read).body == "network of a") ++right;
    });
  }
  for (std::thread& client : clients) client.join();
  EXPECT_EQ(reads.load(), 1);
  EXPECT_EQ(right.load(), 8);
}

}  // namespace
}  // namespace nscd::app
