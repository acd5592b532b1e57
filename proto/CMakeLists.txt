# Generated C++ (protobuf + gRPC) for the service API, and Python stubs for clients and the
# Python integration tests (build/proto/python, use with Debian's /usr/bin/python3).
set(stevedore_protos
  stevedore/v1/geometry.proto
  stevedore/v1/scan.proto
  stevedore/v1/detection.proto
  stevedore/v1/service.proto
  stevedore/v1/recording.proto
  grpc/health/v1/health.proto)
set(gen_cpp ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(gen_py ${CMAKE_CURRENT_BINARY_DIR}/python)
file(MAKE_DIRECTORY ${gen_cpp} ${gen_py})
get_target_property(grpc_cpp_plugin gRPC::grpc_cpp_plugin LOCATION)
get_target_property(grpc_python_plugin gRPC::grpc_python_plugin LOCATION)

set(cpp_sources)
set(py_sources)
foreach(proto ${stevedore_protos})
  string(REGEX REPLACE "\\.proto$" "" stem ${proto})
  set(outs ${gen_cpp}/${stem}.pb.cc ${gen_cpp}/${stem}.pb.h)
  set(py_outs ${gen_py}/${stem}_pb2.py)
  if(proto MATCHES "service.proto$|health.proto$")
    list(APPEND outs ${gen_cpp}/${stem}.grpc.pb.cc ${gen_cpp}/${stem}.grpc.pb.h)
    list(APPEND py_outs ${gen_py}/${stem}_pb2_grpc.py)
  endif()
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${gen_cpp}
            --grpc_out=${gen_cpp} --plugin=protoc-gen-grpc=${grpc_cpp_plugin} ${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    COMMENT "protoc (C++) ${proto}" VERBATIM)
  add_custom_command(
    OUTPUT ${py_outs}
    COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --python_out=${gen_py}
            --grpc_out=${gen_py} --plugin=protoc-gen-grpc=${grpc_python_plugin} ${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    COMMENT "protoc (Python) ${proto}" VERBATIM)
  foreach(f ${outs})
    if(f MATCHES "\\.cc$")
      list(APPEND cpp_sources ${f})
    endif()
  endforeach()
  list(APPEND py_sources ${py_outs})
endforeach()

# protoc's grpc_out for a file without services writes nothing; only service files list them.
add_library(stevedore_proto STATIC ${cpp_sources})
target_include_directories(stevedore_proto SYSTEM PUBLIC ${gen_cpp})
target_link_libraries(stevedore_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set_target_properties(stevedore_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_custom_target(stevedore_proto_python ALL DEPENDS ${py_sources})

# The conversions between vision/ types and the messages: shared by the service, the recorder
# and the clients in tests and tools.
add_library(stevedore_wire STATIC convert.cpp)
target_include_directories(stevedore_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(stevedore_wire PUBLIC stevedore_proto stevedore_vision PRIVATE stevedore_pose)
stevedore_set_warnings(stevedore_wire)

# The segmenters' result message (the gRPC Segment call): its own target so that stevedore_wire
# does not link the segmenters.
add_library(stevedore_wire_segmentation STATIC segmentation_convert.cpp)
target_link_libraries(stevedore_wire_segmentation PUBLIC stevedore_wire stevedore_segmenters)
stevedore_set_warnings(stevedore_wire_segmentation)

# The Python stubs for the installed client (cmake/StevedorePackage.cmake).
install(DIRECTORY ${gen_py}/ DESTINATION lib/stevedore/python PATTERN __pycache__ EXCLUDE)
