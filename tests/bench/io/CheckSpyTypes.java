// Decodes every message of an LCM log as lcm-spy does: the type is looked up by the
// message's fingerprint in lcm-spy's own type database (lcm.spy.LCMTypeDatabase, which
// scans the class path, where agvlcm.jar is), then decoded by that class.
//
// Usage: java -cp agvlcm.jar:lcm.jar:DIR CheckSpyTypes LOG [TYPE...]
// Exit 1 with "LOG: event N on CHANNEL: error: ..." when a message has no type or does not
// decode, or when a TYPE named never occurs.
import java.io.ByteArrayInputStream;
import java.io.DataInputStream;
import java.io.EOFException;
import java.util.TreeMap;

import lcm.logging.Log;
import lcm.spy.LCMTypeDatabase;

public class CheckSpyTypes {
  static void fail(String message) {
    System.err.println(message);
    System.exit(1);
  }

  public static void main(String[] args) throws Exception {
    if (args.length < 1) fail("usage: CheckSpyTypes LOG [TYPE...]");
    LCMTypeDatabase types = new LCMTypeDatabase();
    Log log = new Log(args[0], "r");
    TreeMap<String, Integer> seen = new TreeMap<>();
    for (;;) {
      Log.Event ev;
      try {
        ev = log.readNext();
      } catch (EOFException end) {
        break;
      }
      long fingerprint = new DataInputStream(new ByteArrayInputStream(ev.data)).readLong();
      Class<?> type = types.getClassByFingerprint(fingerprint);
      if (type == null) {
        fail(String.format("%s: event %d on %s: error: no type on the class path has fingerprint 0x%016x", args[0],
                           ev.eventNumber, ev.channel, fingerprint));
      }
      try {
        type.getConstructor(byte[].class).newInstance((Object) ev.data);
      } catch (Exception e) {
        fail(String.format("%s: event %d on %s: error: %s does not decode: %s", args[0], ev.eventNumber, ev.channel,
                           type.getSimpleName(), e.getCause() != null ? e.getCause() : e));
      }
      seen.merge(type.getSimpleName(), 1, Integer::sum);
    }
    for (int i = 1; i < args.length; ++i) {
      if (!seen.containsKey(args[i])) fail(args[0] + ": error: no message of type " + args[i]);
    }
    StringBuilder line = new StringBuilder();
    for (var e : seen.entrySet()) line.append(line.length() == 0 ? "" : " ").append(e.getKey()).append('=').append(e.getValue());
    System.out.println(line);
  }
}
