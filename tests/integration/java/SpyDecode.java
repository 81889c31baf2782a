// SpyDecode - decodes LCM messages the way lcm-spy does, for
// tests/integration/test_spy.py: lcm.spy.LCMTypeDatabase finds every LCM
// type on the classpath (CLASSPATH, as lcm-spy is given our jar) by its
// LCM_FINGERPRINT, a message's first 8 bytes pick its class, and the class's
// byte[] constructor decodes it (and checks the fingerprint again).
//
// Usage: java -Djava.awt.headless=true -cp lcm.jar:apq_types.jar:DIR SpyDecode FILE...
// Prints "type <class name>" for every type found, then per FILE one line:
// "<file>\t<class name>\t<field>=<value>\t..." (public instance fields sorted
// by name; arrays as [a, b]), or "<file>\tERROR\t<reason>". Exit 0.
import java.lang.reflect.Array;
import java.lang.reflect.Field;
import java.lang.reflect.Modifier;
import java.nio.ByteBuffer;
import java.nio.file.Files;
import java.nio.file.Paths;
import java.util.ArrayList;
import java.util.Comparator;
import java.util.List;

public class SpyDecode {
    public static void main(String[] args) throws Exception {
        // lcm-spy's own database (it prints "Found N LCM types") does the lookups;
        // the list of types comes from the same discovery, which it keeps private.
        lcm.spy.LCMTypeDatabase db = new lcm.spy.LCMTypeDatabase();
        List<String> names = new ArrayList<>();
        lcm.util.ClassDiscoverer.findClasses((jar, cls) -> {
            try {
                cls.getField("LCM_FINGERPRINT");
                names.add(cls.getName());
            } catch (NoSuchFieldException e) {
                // not an LCM type
            }
        });
        names.sort(null);
        for (String n : names) {
            System.out.println("type " + n);
        }
        for (String path : args) {
            byte[] data = Files.readAllBytes(Paths.get(path));
            StringBuilder line = new StringBuilder(path);
            try {
                long fingerprint = ByteBuffer.wrap(data, 0, 8).getLong();
                Class<?> cls = db.getClassByFingerprint(fingerprint);
                if (cls == null) {
                    throw new IllegalArgumentException(String.format("no type with fingerprint %016x", fingerprint));
                }
                Object msg = cls.getConstructor(byte[].class).newInstance((Object) data);
                line.append('\t').append(cls.getName());
                Field[] fields = cls.getFields();
                java.util.Arrays.sort(fields, Comparator.comparing(Field::getName));
                for (Field f : fields) {
                    if (Modifier.isStatic(f.getModifiers())) {
                        continue;
                    }
                    line.append('\t').append(f.getName()).append('=').append(show(f.get(msg)));
                }
            } catch (Exception e) {
                Throwable cause = e.getCause() != null ? e.getCause() : e;
                line.append("\tERROR\t").append(cause);
            }
            System.out.println(line);
        }
    }

    static String show(Object v) {
        if (v != null && v.getClass().isArray()) {
            StringBuilder b = new StringBuilder("[");
            for (int i = 0; i < Array.getLength(v); i++) {
                b.append(i > 0 ? ", " : "").append(show(Array.get(v, i)));
            }
            return b.append(']').toString();
        }
        return String.valueOf(v);
    }
}
