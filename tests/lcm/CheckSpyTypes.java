// Checks, on lcm-spy's own class path, that every gpmpc type is a class with
// the pinned LCM_FINGERPRINT and that lcm-spy's type database (the classpath
// scan lcm-spy uses to decode a channel) maps that fingerprint to the class.
//
// With --decode DIR it also decodes what C++ encodes, as lcm-spy does: for
// each type, DIR/<class>.bin (a sample written by lcm_log_probe) is looked
// up by its first 8 bytes in the type database and read with the class's
// DataInput constructor; every field must equal DIR/<class>.fields
// ("name value" or "name[i] value" lines; reals compared as doubles), and
// encoding the Java object again must give the same bytes.
//
// Usage: java -cp <lcm-spy class path>:<dir> CheckSpyTypes [--decode DIR] CLASS=HEX...
import java.io.ByteArrayOutputStream;
import java.io.DataOutputStream;
import java.lang.reflect.Array;
import java.lang.reflect.Field;
import java.lang.reflect.Modifier;
import java.nio.ByteBuffer;
import java.nio.charset.StandardCharsets;
import java.nio.file.Files;
import java.nio.file.Path;
import java.nio.file.Paths;
import java.util.Arrays;
import java.util.HashSet;
import java.util.List;
import java.util.Set;

public class CheckSpyTypes {
  public static void main(String[] args) throws Exception {
    lcm.spy.LCMTypeDatabase database = new lcm.spy.LCMTypeDatabase();
    int failures = 0;
    int types = 0;
    Path decodeDir = null;
    for (int a = 0; a < args.length; ++a) {
      String arg = args[a];
      if (arg.equals("--decode")) {
        decodeDir = Paths.get(args[++a]);
        continue;
      }
      ++types;
      int failuresBefore = failures;
      String[] parts = arg.split("=", 2);
      String className = parts[0];
      long pinned = Long.parseUnsignedLong(parts[1].replaceFirst("^0x", ""), 16);

      Class<?> type;
      try {
        type = Class.forName(className);
      } catch (ClassNotFoundException e) {
        System.out.println("FAIL " + className + ": not on the class path");
        ++failures;
        continue;
      }
      if (!lcm.lcm.LCMEncodable.class.isAssignableFrom(type)) {
        System.out.println("FAIL " + className + ": not an lcm.lcm.LCMEncodable");
        ++failures;
      }
      Field field = type.getField("LCM_FINGERPRINT");
      if (!Modifier.isStatic(field.getModifiers())) {
        System.out.println("FAIL " + className + ": LCM_FINGERPRINT is not static");
        ++failures;
        continue;
      }
      long fingerprint = field.getLong(null);
      if (fingerprint != pinned) {
        System.out.printf("FAIL %s: LCM_FINGERPRINT 0x%016x, pinned 0x%016x%n",
            className, fingerprint, pinned);
        ++failures;
      }
      Class<?> found = database.getClassByFingerprint(pinned);
      if (found != type) {
        System.out.println("FAIL " + className + ": lcm-spy's type database maps its fingerprint to "
            + (found == null ? "nothing" : found.getName()));
        ++failures;
      }
      if (decodeDir != null) {
        failures += checkDecodes(database, decodeDir, className);
      }
      if (failures == failuresBefore) {
        System.out.printf("ok   %s 0x%016x%s%n", className, fingerprint,
            decodeDir == null ? "" : ", decodes C++'s sample field by field");
      }
    }
    if (types == 0) {
      System.out.println("FAIL no types given");
      ++failures;
    }
    System.exit(failures == 0 ? 0 : 1);
  }

  // The failures of decoding DIR/<className>.bin.
  static int checkDecodes(lcm.spy.LCMTypeDatabase database, Path dir, String className) throws Exception {
    byte[] bytes = Files.readAllBytes(dir.resolve(className + ".bin"));
    List<String> expected = Files.readAllLines(dir.resolve(className + ".fields"), StandardCharsets.UTF_8);
    if (bytes.length < 8) {
      System.out.println("FAIL " + className + ": the C++ sample has " + bytes.length + " bytes");
      return 1;
    }
    // lcm-spy's way (lcm.spy.Spy.messageReceived): the class by the
    // payload's fingerprint, then its DataInput constructor.
    Class<?> type = database.getClassByFingerprint(ByteBuffer.wrap(bytes, 0, 8).getLong());
    if (type == null || !type.getName().equals(className)) {
      System.out.println("FAIL " + className + ": the C++ sample's fingerprint maps to "
          + (type == null ? "nothing" : type.getName()));
      return 1;
    }
    Object message = type.getConstructor(java.io.DataInput.class)
        .newInstance(new lcm.lcm.LCMDataInputStream(bytes));

    int failures = 0;
    Set<String> seen = new HashSet<>();
    for (String line : expected) {
      if (line.isEmpty()) continue;
      String[] parts = line.split(" ", 2);
      String name = parts[0];
      String value = parts.length > 1 ? parts[1] : "";
      int index = -1;
      int bracket = name.indexOf('[');
      if (bracket >= 0) {
        index = Integer.parseInt(name.substring(bracket + 1, name.length() - 1));
        name = name.substring(0, bracket);
      }
      seen.add(name);
      Field field = type.getField(name);
      Object actual = index >= 0 ? Array.get(field.get(message), index) : field.get(message);
      if (!sameValue(actual, value)) {
        System.out.println("FAIL " + className + ": " + parts[0] + " is " + actual + " in Java, " + value + " in C++");
        ++failures;
      }
    }
    // Every field of the class is in the C++ list: none left unchecked.
    for (Field field : type.getFields()) {
      if (Modifier.isStatic(field.getModifiers())) continue;
      if (!seen.contains(field.getName())) {
        System.out.println("FAIL " + className + ": field " + field.getName() + " is not in the C++ sample's list");
        ++failures;
      }
    }
    ByteArrayOutputStream encoded = new ByteArrayOutputStream();
    ((lcm.lcm.LCMEncodable) message).encode(new DataOutputStream(encoded));
    if (!Arrays.equals(encoded.toByteArray(), bytes)) {
      System.out.println("FAIL " + className + ": Java encodes the decoded message to other bytes than C++");
      ++failures;
    }
    return failures;
  }

  static boolean sameValue(Object actual, String expected) {
    if (actual instanceof Double) {
      return ((Double) actual).doubleValue() == Double.parseDouble(expected);
    }
    if (actual instanceof Long || actual instanceof Integer || actual instanceof Short) {
      return ((Number) actual).longValue() == Long.parseLong(expected);
    }
    if (actual instanceof Byte) {
      // lcm-gen's int8_t and byte are both Java bytes; compare as the same
      // 8 bits, C++ printing byte fields 0..255 and int8_t -128..127.
      return ((Byte) actual).byteValue() == (byte) Long.parseLong(expected);
    }
    return String.valueOf(actual).equals(expected);
  }
}
