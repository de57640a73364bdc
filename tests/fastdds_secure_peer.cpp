// A secured Fast DDS participant set up from one SROS2 enclave as rmw_fastrtps sets one up (the
// six DDS Security files, the participant named after the enclave, USER_DATA
// "enclave=<name>;"). It reads /joint_states and may publish one /goal_pose; tests/fastdds_peer.py
// runs it beside the secured suite. Built against Debian's libfastrtps (2.9), not Jazzy's rmw.
//
//   fastdds_secure_peer DOMAIN ENCLAVE_DIR|- ENCLAVE SECONDS [X Y AT]
//
// ENCLAVE_DIR "-": no security. X Y AT: a goal_pose at (X, Y) in base_link, sent AT seconds
// after the start once the goal writer is matched (a user would wait for the suite to be up).
// SECONDS 0: until standard input closes. Lines on stdout (or the file PEER_REPORT names):
// "peer: authorized", "peer: goal writer refused", "peer: goal sent", "peer: recording" at the
// first sample, "peer: joint_states N q1 q2 ...", and Fast DDS's own log lines (warnings and
// errors), which the test counts. PEER_RECORD names a file that gets every sample, one line
// each: "SEC NANOSEC N NAME... P POSITION... M VELOCITY..." (tests/judge_peer.py --fastdds).

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using eprosima::fastcdr::Cdr;
using eprosima::fastcdr::FastBuffer;

struct JointState {
  int32_t sec = 0;
  uint32_t nanosec = 0;
  std::string frame_id;
  std::vector<std::string> name;
  std::vector<double> position, velocity, effort;
};

struct PoseStamped {
  int32_t sec = 0;
  uint32_t nanosec = 0;
  std::string frame_id = "base_link";
  double p[3] = {0, 0, 0};
  double q[4] = {0, 0, 0, 1};  // x y z w
};

// The CDR of a ROS 2 message with the plain (XCDR1) encapsulation, as rmw_fastrtps writes it.
template <typename T>
class RosType : public fdds::TopicDataType {
 public:
  RosType(const char* name, uint32_t max_size) {
    setName(name);
    m_typeSize = max_size + 4;  // + the encapsulation header
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->max_size);
    Cdr cdr(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    payload->encapsulation = cdr.endianness() == Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
    try {
      cdr.serialize_encapsulation();
      write(cdr, *static_cast<T*>(data));
    } catch (...) {
      return false;
    }
    payload->length = static_cast<uint32_t>(cdr.getSerializedDataLength());
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->length);
    Cdr cdr(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    try {
      cdr.read_encapsulation();
      read(cdr, *static_cast<T*>(data));
    } catch (...) {
      return false;
    }
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void*) override {
    return [this] { return m_typeSize; };
  }
  void* createData() override { return new T(); }
  void deleteData(void* data) override { delete static_cast<T*>(data); }
  bool getKey(void*, rtps::InstanceHandle_t*, bool) override { return false; }

 private:
  static void write(Cdr& c, const PoseStamped& m) {
    c << m.sec << m.nanosec << m.frame_id;
    for (double v : m.p) c << v;
    for (double v : m.q) c << v;
  }
  static void read(Cdr& c, JointState& m) {
    c >> m.sec >> m.nanosec >> m.frame_id >> m.name >> m.position >> m.velocity >> m.effort;
  }
  static void write(Cdr&, const JointState&) { throw std::runtime_error("not written"); }
  static void read(Cdr&, PoseStamped&) { throw std::runtime_error("not read"); }
};

static FILE* report = stdout;

static void write_sample(FILE* f, const JointState& m) {
  std::fprintf(f, "%d %u %zu", m.sec, m.nanosec, m.name.size());
  for (const auto& n : m.name) std::fprintf(f, " %s", n.c_str());
  std::fprintf(f, " %zu", m.position.size());
  for (double v : m.position) std::fprintf(f, " %.17g", v);
  std::fprintf(f, " %zu", m.velocity.size());
  for (double v : m.velocity) std::fprintf(f, " %.17g", v);
  std::fprintf(f, "\n");
}

struct Listener : fdds::DomainParticipantListener {
  std::atomic<int> goal_matches{0};
  void onParticipantAuthentication(fdds::DomainParticipant*,
                                   rtps::ParticipantAuthenticationInfo&& info) override {
    const bool ok = info.status == rtps::ParticipantAuthenticationInfo::AUTHORIZED_PARTICIPANT;
    std::fprintf(report, "peer: %s\n", ok ? "authorized" : "unauthorized");
    std::fflush(report);
  }
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    goal_matches = s.current_count;
  }
};

static void set_security(fdds::DomainParticipantQos& qos, const std::string& dir) {
  auto& p = qos.properties().properties();
  const std::string f = "file://" + dir + "/";
  p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", f + "identity_ca.cert.pem");
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", f + "cert.pem");
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", f + "key.pem");
  p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", f + "permissions_ca.cert.pem");
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", f + "governance.p7s");
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", f + "permissions.p7s");
  p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

int main(int argc, char** argv) {
  if (argc != 5 && argc != 8) {
    std::fprintf(stderr, "usage: %s DOMAIN ENCLAVE_DIR|- ENCLAVE SECONDS [X Y AT]\n", argv[0]);
    return 2;
  }
  const int domain = std::atoi(argv[1]);
  const std::string dir = argv[2], enclave = argv[3];
  const double seconds = std::atof(argv[4]);
  if (const char* path = std::getenv("PEER_REPORT")) report = std::fopen(path, "w");
  if (report == nullptr) return 2;
  FILE* record = nullptr;
  if (const char* path = std::getenv("PEER_RECORD")) record = std::fopen(path, "w");
  std::atomic<bool> input_closed{false};
  if (seconds <= 0.0) {
    std::thread([&input_closed] {
      while (std::fgetc(stdin) != EOF) {
      }
      input_closed = true;
    }).detach();
  }
  const bool send_goal = argc == 8;
  const double goal_at = send_goal ? std::atof(argv[7]) : 0.0;
  fdds::Log::SetVerbosity(fdds::Log::Kind::Warning);
  fdds::Log::ReportFilenames(false);

  fdds::DomainParticipantQos qos;
  qos.name(enclave);
  const std::string user_data = "enclave=" + enclave + ";";
  qos.user_data().setValue(std::vector<rtps::octet>(user_data.begin(), user_data.end()));
  if (dir != "-") set_security(qos, dir);
  Listener listener;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  auto* participant = factory->create_participant(domain, qos, &listener, fdds::StatusMask::none());
  if (participant == nullptr) {
    std::fprintf(report, "peer: participant refused\n");
    return 1;
  }
  fdds::TypeSupport js_type(new RosType<JointState>("sensor_msgs::msg::dds_::JointState_", 4096));
  fdds::TypeSupport pose_type(new RosType<PoseStamped>("geometry_msgs::msg::dds_::PoseStamped_", 256));
  js_type.register_type(participant);
  pose_type.register_type(participant);

  auto* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  auto* js_topic = participant->create_topic("rt/joint_states", js_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  rq.history().depth = 100;
  auto* reader = subscriber->create_datareader(js_topic, rq);

  fdds::DataWriter* writer = nullptr;
  if (send_goal) {
    auto* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    auto* pose_topic = participant->create_topic("rt/goal_pose", pose_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
    wq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    wq.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    writer = publisher->create_datawriter(pose_topic, wq, &listener);
    if (writer == nullptr) std::fprintf(report, "peer: goal writer refused\n");
  }

  long heard = 0;
  JointState last, sample;
  fdds::SampleInfo info;
  bool sent = false;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  while (seconds > 0.0 ? elapsed() < seconds : !input_closed) {
    while (reader != nullptr && reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (++heard == 1) {
        std::fprintf(report, "peer: recording\n");
        std::fflush(report);
      }
      if (record != nullptr) write_sample(record, sample);
      last = sample;
    }
    if (writer != nullptr && !sent && listener.goal_matches > 0 && elapsed() >= goal_at) {
      PoseStamped goal;
      goal.p[0] = std::atof(argv[5]);
      goal.p[1] = std::atof(argv[6]);
      sent = writer->write(&goal);
      std::fprintf(report, "peer: goal %s\n", sent ? "sent" : "not written");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::fprintf(report, "peer: joint_states %ld", heard);
  for (double q : last.position) std::fprintf(report, " %.9f", q);
  std::fprintf(report, "\n");
  std::fclose(report);
  if (record != nullptr) std::fclose(record);
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  fdds::Log::Flush();
  return 0;
}
