#include "plc/modbus_push_client.hpp"

#include <arpa/inet.h>
#include <modbus/modbus.h>

#include <algorithm>
#include <condition_variable>

#include "plc/backend_worker.hpp"

namespace stevedore::plc {

namespace {
Status RangeError(const std::string& field, long long value, const std::string& bound) {
  return OutOfRange("modbus_push." + field + " = " + std::to_string(value) + ", must be " + bound);
}
}  // namespace

Status ModbusPushConfig::Validate() const {
  in_addr addr{};
  if (inet_pton(AF_INET, plc_host.c_str(), &addr) != 1)
    return InvalidArgument("modbus_push.plc_host = '" + plc_host + "', must be an IPv4 address");
  if (plc_port < 1 || plc_port > 65535) return RangeError("plc_port", plc_port, "in 1..65535");
  if (unit_id < 0 || unit_id > 255) return RangeError("unit_id", unit_id, "in 0..255");
  if (command_address < 0 || command_address > 65536 - kPlcBlockSize)
    return RangeError("command_address", command_address, "in 0..65504");
  if (result_address < 0 || result_address > 65536 - kVisionBlockSize)
    return RangeError("result_address", result_address, "in 0..65416");
  if (command_address < result_address + kVisionBlockSize &&
      result_address < command_address + kPlcBlockSize)
    return InvalidArgument("modbus_push.command_address = " + std::to_string(command_address) +
                           " (32 registers) overlaps result_address = " +
                           std::to_string(result_address) + " (120 registers)");
  if (cycle_ms < 5 || cycle_ms > 10000) return RangeError("cycle_ms", cycle_ms, "in 5..10000");
  if (response_timeout_ms < 10 || response_timeout_ms > 10000)
    return RangeError("response_timeout_ms", response_timeout_ms, "in 10..10000");
  if (reconnect_initial_ms < 10 || reconnect_initial_ms > 60000)
    return RangeError("reconnect_initial_ms", reconnect_initial_ms, "in 10..60000");
  if (reconnect_max_ms < reconnect_initial_ms || reconnect_max_ms > 600000)
    return RangeError("reconnect_max_ms", reconnect_max_ms, "in reconnect_initial_ms..600000");
  if (sensor_poll_ms < 10 || sensor_poll_ms > 60000)
    return RangeError("sensor_poll_ms", sensor_poll_ms, "in 10..60000");
  return handshake.Validate();
}

struct ModbusPushClient::Impl {
  Impl(const ModbusPushConfig& c, PlcBackend* b)
      : config(c), backend(b), handshake(c.handshake, Handshake::Clock::now()) {}
  ~Impl() {
    if (ctx) modbus_free(ctx);
  }
  ModbusPushConfig config;
  PlcBackend* backend;
  modbus_t* ctx = nullptr;  // client thread only
  mutable std::mutex mu;    // guards handshake, stats, stop
  std::condition_variable stop_cv;
  std::condition_variable written_cv;  ///< a block write succeeded (Stop waits for one)
  bool stop = false;
  Handshake handshake;
  ModbusPushStats stats;
  std::unique_ptr<BackendWorker> worker;
};

Expected<std::unique_ptr<ModbusPushClient>> ModbusPushClient::Start(const ModbusPushConfig& config,
                                                                    PlcBackend* backend) {
  if (Status s = config.Validate(); !s.ok()) return s;
  if (!backend) return InvalidArgument("ModbusPushClient::Start: backend is null");
  auto impl = std::make_unique<Impl>(config, backend);
  impl->handshake.SetSensorOk(backend->SensorOk());
  impl->ctx = modbus_new_tcp(config.plc_host.c_str(), config.plc_port);
  if (!impl->ctx) return Internal("modbus_push: cannot allocate the context");
  modbus_set_slave(impl->ctx, config.unit_id);
  const auto to = static_cast<uint32_t>(config.response_timeout_ms);
  modbus_set_response_timeout(impl->ctx, to / 1000, (to % 1000) * 1000);
  std::unique_ptr<ModbusPushClient> client(new ModbusPushClient(std::move(impl)));
  Impl& i = *client->impl_;
  i.worker =
      std::make_unique<BackendWorker>(i.backend, &i.mu, &i.handshake, i.config.sensor_poll_ms);
  client->thread_ = std::thread([c = client.get()] { c->Loop(); });
  return client;
}

ModbusPushClient::ModbusPushClient(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

ModbusPushClient::~ModbusPushClient() { Stop(); }

void ModbusPushClient::Stop() {
  // As ModbusServer::Stop: refuse new backend commands, finish the accepted one while the
  // cycle goes on, and let one more block write carry its answer to the PLC (bounded by a
  // second: a PLC that cannot be reached does not hold up the stop).
  if (thread_.joinable() && impl_->worker) {
    {
      std::lock_guard<std::mutex> lock(impl_->mu);
      impl_->handshake.RefuseBackendCommands();
    }
    impl_->worker->Stop();
    std::unique_lock<std::mutex> lock(impl_->mu);
    const uint64_t writes = impl_->stats.block_writes;
    if (impl_->stats.connected)
      impl_->written_cv.wait_for(lock, std::chrono::seconds(1),
                                 [&] { return impl_->stats.block_writes > writes; });
  }
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->stop = true;
  }
  impl_->stop_cv.notify_all();
  if (thread_.joinable()) thread_.join();
  if (impl_->worker) impl_->worker->Stop();
}

void ModbusPushClient::PublishResult(PlcResult result) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->handshake.Publish(std::move(result), Handshake::Clock::now());
}

ModbusPushStats ModbusPushClient::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  ModbusPushStats st = impl_->stats;
  st.commands_run = impl_->worker ? impl_->worker->commands_run() : 0;
  return st;
}

Handshake::VisionBlock ModbusPushClient::VisionBlock() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->handshake.vision();
}

void ModbusPushClient::Loop() {
  Impl& s = *impl_;
  const ModbusPushConfig& c = s.config;
  bool connected = false;
  bool first_connection = true;
  int backoff_ms = c.reconnect_initial_ms;
  std::optional<Handshake::VisionBlock> written;  // what the PLC holds, as far as we know
  std::unique_lock<std::mutex> lock(s.mu);
  // Sleeps `ms` or until Stop; false when stopping.
  auto wait = [&](int ms) {
    return !s.stop_cv.wait_for(lock, std::chrono::milliseconds(ms), [&s] { return s.stop; });
  };
  while (!s.stop) {
    if (!connected) {
      lock.unlock();
      const bool ok = modbus_connect(s.ctx) == 0;
      lock.lock();
      if (!ok) {
        ++s.stats.connect_failures;
        s.stats.backoff_ms = backoff_ms;
        if (!wait(backoff_ms)) break;
        backoff_ms = std::min(backoff_ms * 2, c.reconnect_max_ms);
        continue;
      }
      connected = true;
      written.reset();
      ++s.stats.connects;
      s.stats.connected = true;
      s.stats.backoff_ms = 0;
    }
    const auto cycle_start = Handshake::Clock::now();
    lock.unlock();
    uint16_t plc[kPlcBlockSize];
    bool io_ok =
        modbus_read_registers(s.ctx, c.command_address, kPlcBlockSize, plc) == kPlcBlockSize;
    lock.lock();
    std::optional<Handshake::VisionBlock> to_write;
    if (io_ok) {
      const auto now = Handshake::Clock::now();
      if (first_connection) {
        s.handshake.AdoptPlcBlock(plc);
        first_connection = false;
      }
      if (std::optional<Work> work = s.handshake.OnPlcBlock(plc, now)) s.worker->Submit(*work);
      s.handshake.Tick(now);
      ++s.stats.cycles;
      backoff_ms = c.reconnect_initial_ms;  // only a working cycle proves the link is back
      if (!written || *written != s.handshake.vision()) to_write = s.handshake.vision();
    }
    if (io_ok && to_write) {
      lock.unlock();
      io_ok = modbus_write_registers(s.ctx, c.result_address, kVisionBlockSize, to_write->data()) ==
              kVisionBlockSize;
      lock.lock();
      if (io_ok) {
        written = *to_write;
        ++s.stats.block_writes;
        s.written_cv.notify_all();
      }
    }
    if (!io_ok) {
      ++s.stats.io_errors;
      modbus_close(s.ctx);
      connected = false;
      s.stats.connected = false;
      s.stats.backoff_ms = backoff_ms;
      if (!wait(backoff_ms)) break;
      backoff_ms = std::min(backoff_ms * 2, c.reconnect_max_ms);
      continue;
    }
    const auto elapsed =
        std::chrono::duration_cast<std::chrono::milliseconds>(Handshake::Clock::now() - cycle_start)
            .count();
    if (!wait(std::max<int>(0, c.cycle_ms - static_cast<int>(elapsed)))) break;
  }
  if (connected) modbus_close(s.ctx);
  s.stats.connected = false;
}

}  // namespace stevedore::plc
